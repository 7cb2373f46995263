# Multi-process tests (issue 3, "Done when"): the REAL service executables, on a domain of their own per
# test (40-59), observed from the test process over DDS (tests/support/harness.hpp).
cdcr_harness_test(cdcr_multiprocess_tests multiprocess multiprocess_test.cpp)
target_link_libraries(cdcr_multiprocess_tests PRIVATE cdcr::recorder cdcr::test_mcap_reference)
