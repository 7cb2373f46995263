# cdcr-plant (docs/services.md): the lockstep membership in LockstepGate (no DDS), the loop in
# PlantService, main.cpp only parses options.
add_library(cdcr_plant_service
  lockstep_gate.cpp
  plant_service_config.cpp
  plant_service.cpp
)
add_library(cdcr::plant_service ALIAS cdcr_plant_service)
target_include_directories(cdcr_plant_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_plant_service PUBLIC cdcr::plant cdcr::services spdlog::spdlog)

add_executable(cdcr-plant main.cpp)
target_link_libraries(cdcr-plant PRIVATE cdcr::plant_service CLI11::CLI11)

cdcr_add_tests(cdcr_plant_service_tests LIBS cdcr::plant_service SOURCES test/lockstep_gate_test.cpp test/command_age_test.cpp)
target_compile_definitions(cdcr_plant_service_tests PRIVATE
  CDCR_PLANT_SERVICE_YAML="${PROJECT_SOURCE_DIR}/deploy/config/plant_service.yaml")
# In-process DDS tests: the project's QoS file turns intraprocess delivery off (Fast DDS#3115).
set(test_qos_file ${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml)
cdcr_add_tests(cdcr_plant_service_dds_tests SERIAL LIBS cdcr::plant_service LABELS dds
               SOURCES test/plant_service_dds_test.cpp)
target_compile_definitions(cdcr_plant_service_dds_tests PRIVATE
  CDCR_QOS_FILE="${test_qos_file}")
