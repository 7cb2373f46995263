# cdcr-supervisor: the daemon (serve) and its client commands. The logic (SupervisorCore) has no DDS;
# the node, the client and the CLI put it on the wire.
add_library(cdcr_supervisor_service
  supervisor_settings.cpp
  supervisor_core.cpp
  supervisor_requests.cpp
  supervisor_cycles.cpp
  supervisor_node.cpp
  client.cpp
  cli.cpp
)
add_library(cdcr::supervisor_service ALIAS cdcr_supervisor_service)
target_include_directories(cdcr_supervisor_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_supervisor_service
  PUBLIC cdcr::supervisor cdcr::services cdcr::model
  PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(cdcr-supervisor main.cpp)
target_link_libraries(cdcr-supervisor PRIVATE cdcr::supervisor_service)

cdcr_add_tests(cdcr_supervisor_core_tests LIBS cdcr::supervisor_service
               SOURCES test/supervisor_core_test.cpp test/supervisor_switch_test.cpp)
target_compile_definitions(cdcr_supervisor_core_tests PRIVATE CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# SERIAL: several participants per test, and one test runs the real executable.
cdcr_add_tests(cdcr_supervisor_dds_tests SERIAL LIBS cdcr::supervisor_service LABELS dds
               SOURCES test/supervisor_dds_test.cpp)
add_dependencies(cdcr_supervisor_dds_tests cdcr-supervisor)
target_compile_definitions(cdcr_supervisor_dds_tests PRIVATE
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml"
  CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CDCR_SUPERVISOR_EXE="$<TARGET_FILE:cdcr-supervisor>")
