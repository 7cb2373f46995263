# The rig's launch file on the emulators (label hardware): real executables started by cdcr-launch.
cdcr_harness_test(cdcr_rig_rehearsal_tests hardware rig_rehearsal_test.cpp)
target_compile_definitions(cdcr_rig_rehearsal_tests PRIVATE CDCR_BINARY_DIR="${CMAKE_BINARY_DIR}")
# The launcher finds the launch file's processes beside itself (the harness depends on the services).
add_dependencies(cdcr_rig_rehearsal_tests cdcr-innfos-emulator cdcr-mti-emulator cdcr-imu-driver)
