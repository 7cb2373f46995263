# Fast DDS layer: the only place raw DDS pointers live (see participant.hpp).
find_package(fastrtps 2.9 REQUIRED)
find_package(Threads REQUIRED)

add_library(cdcr_services
  participant.cpp
  endpoint.cpp
  wait_loop.cpp
  stop_signals.cpp
  node.cpp
  record_batch.cpp
)
add_library(cdcr::services ALIAS cdcr_services)
target_include_directories(cdcr_services PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_services PUBLIC cdcr::idl cdcr::config spdlog::spdlog PRIVATE fastrtps Threads::Threads CLI11::CLI11)
# Where a service finds the QoS file when neither --qos nor FASTRTPS_DEFAULT_PROFILES_FILE names one.
target_compile_definitions(cdcr_services PRIVATE
  CDCR_SOURCE_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml"
  CDCR_INSTALLED_QOS_FILE="${CMAKE_INSTALL_PREFIX}/share/cdcr/qos/cdcr_qos.xml")

# One-hop latency between two processes (not a test: it reports a distribution, see --help).
add_executable(cdcr-dds-latency tools/dds_latency.cpp)
target_link_libraries(cdcr-dds-latency PRIVATE cdcr::services CLI11::CLI11)

# Child process for the multi-process tests (a writer to SIGKILL, a loop to SIGTERM).
add_executable(cdcr_dds_test_helper test/dds_test_helper.cpp)
target_link_libraries(cdcr_dds_test_helper PRIVATE cdcr::services)
set_target_properties(cdcr_dds_test_helper PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

# SERIAL: a test SIGKILLs a writer; Fast DDS 2.9.1 shared memory then aborted (mutex of a dead owner)
# once in an earlier full `ctest -j2` run, never in six runs on its own.
cdcr_add_tests(cdcr_services_tests SERIAL LIBS cdcr::services LABELS dds
               SOURCES test/services_test.cpp test/one_writer_test.cpp test/shm_tracker.cpp test/node_test.cpp test/cycle_join_test.cpp)
add_dependencies(cdcr_services_tests cdcr_dds_test_helper)
target_compile_definitions(cdcr_services_tests PRIVATE
  CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml"
  CDCR_DDS_TEST_HELPER="$<TARGET_FILE:cdcr_dds_test_helper>")
target_compile_definitions(cdcr_dds_test_helper PRIVATE
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml")

# The record batch framing and batcher; its own binary because it interposes malloc to count
# allocations (tests/support/malloc_counter.hpp).
cdcr_add_tests(cdcr_record_batch_tests LIBS cdcr::services LABELS dds
               SOURCES test/record_batch_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/malloc_counter.cpp)
target_compile_definitions(cdcr_record_batch_tests PRIVATE CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml")
