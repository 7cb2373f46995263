# DDS Security tests (issue 4, "DDS Security"; label security; docs/security.md): the real services with
# deploy/security/make_pki.sh's identities. Domains 70-79. The test PKIs are made by the script on the
# first run and kept in the build tree (CDCR_SEC_PKI_DIR) until the script changes.
if(NOT COMMAND cdcr_harness_test)
  return()   # tests/support (the harness) is not part of this tree
endif()
cdcr_harness_test(cdcr_security_tests security security_test.cpp)
target_link_libraries(cdcr_security_tests PRIVATE cdcr::supervisor_service)   # supervisor::service_alive
target_compile_definitions(cdcr_security_tests PRIVATE CDCR_SEC_PKI_DIR="${CMAKE_BINARY_DIR}/tests/security-pki")
