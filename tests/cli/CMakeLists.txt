# The executables' handling of bad input, from the outside (exit codes and messages).
add_test(NAME cdcr_bad_input_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bad_input_test.sh $<TARGET_FILE_DIR:cdcr-sim>)
set_tests_properties(cdcr_bad_input_cli PROPERTIES LABELS "cli" TIMEOUT 300)
add_test(NAME cdcr_print_config_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/print_config_test.sh $<TARGET_FILE_DIR:cdcr-sim>)
set_tests_properties(cdcr_print_config_cli PROPERTIES LABELS "cli" TIMEOUT 300)
