# cdcr-controller (docs/services.md, "Controllers"): library with the logic, thin main.
add_library(cdcr_controller_service controller_cycle.cpp controller_service.cpp)
add_library(cdcr::controller_service ALIAS cdcr_controller_service)
target_include_directories(cdcr_controller_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_controller_service PUBLIC cdcr::controller cdcr::services cdcr::model spdlog::spdlog)

add_executable(cdcr-controller main.cpp)
target_link_libraries(cdcr-controller PRIVATE cdcr::controller_service CLI11::CLI11)

# The cycle logic without DDS: role, handover, switch, fallback, reference checks.
cdcr_add_tests(cdcr_controller_service_tests LIBS cdcr::controller_service SOURCES test/controller_cycle_test.cpp)
# Interposes malloc to count allocations (tests/support/malloc_counter.hpp): its own executable.
cdcr_add_tests(cdcr_controller_service_rt_tests LIBS cdcr::controller_service SOURCES test/cycle_no_alloc_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/malloc_counter.cpp)
# In-process peers over DDS (domains 25-29). SERIAL: several participants in one process.
cdcr_add_tests(cdcr_controller_service_dds_tests SERIAL LIBS cdcr::controller_service LABELS dds
               SOURCES test/controller_service_dds_test.cpp)
target_compile_definitions(cdcr_controller_service_dds_tests PRIVATE
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml")
add_dependencies(cdcr_controller_service_dds_tests cdcr-controller)
target_compile_definitions(cdcr_controller_service_dds_tests PRIVATE
  CDCR_CONTROLLER_EXE="$<TARGET_FILE:cdcr-controller>"
  CDCR_SERVICE_CONFIG="${PROJECT_SOURCE_DIR}/deploy/config/controller_service.yaml")
