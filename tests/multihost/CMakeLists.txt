# Two-host tests (issue 4, "Two hosts"; label multihost): the rig's and the workstation's launch files
# in two network namespaces joined by a veth pair (needs root: skipped with the reason otherwise),
# plus checks of the host profiles (deploy/hosts/) that need no root. Domains 60-69.
if(NOT COMMAND cdcr_harness_test)
  return()   # tests/support (the harness) is not part of this tree
endif()
cdcr_harness_test(cdcr_multihost_tests multihost multihost_test.cpp)
target_link_libraries(cdcr_multihost_tests PRIVATE cdcr::recorder cdcr::motor_bridge)
target_compile_definitions(cdcr_multihost_tests PRIVATE
  CDCR_BINARY_DIR="${CMAKE_BINARY_DIR}"                  # install.sh --dry-run --build-dir
  CDCR_MH_LOG_DIR="${CMAKE_BINARY_DIR}/multihost-logs")   # per test: launcher logs, process logs, recording
