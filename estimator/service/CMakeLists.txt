# cdcr-imu-estimator (docs/services.md): library with the logic, thin main.
add_library(cdcr_estimator_service imu_estimator_core.cpp imu_estimator.cpp)
add_library(cdcr::estimator_service ALIAS cdcr_estimator_service)
target_include_directories(cdcr_estimator_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_estimator_service PUBLIC cdcr::estimator cdcr::services cdcr::model spdlog::spdlog PRIVATE cdcr::config)

add_executable(cdcr-imu-estimator main.cpp)
target_link_libraries(cdcr-imu-estimator PRIVATE cdcr::estimator_service CLI11::CLI11)

# SERIAL: several DDS participants in one process (shared memory under a loaded ctest -j).
cdcr_add_tests(cdcr_estimator_service_tests SERIAL LIBS cdcr::estimator_service cdcr::plant cdcr::config LABELS dds
               SOURCES test/imu_estimator_test.cpp test/imu_estimator_core_test.cpp)
target_compile_definitions(cdcr_estimator_service_tests PRIVATE
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml")
add_dependencies(cdcr_estimator_service_tests cdcr-imu-estimator)
target_compile_definitions(cdcr_estimator_service_tests PRIVATE
  CDCR_ESTIMATOR_EXE="$<TARGET_FILE:cdcr-imu-estimator>"
  CDCR_SERVICE_CONFIG="${PROJECT_SOURCE_DIR}/deploy/config/imu_estimator.yaml")
