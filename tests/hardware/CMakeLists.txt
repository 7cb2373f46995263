# The rig's launch file on the emulators (label hardware): real executables started by cdcr-launch.
cdcr_add_tests(cdcr_rig_rehearsal_tests SERIAL LIBS cdcr::launch cdcr::services yaml-cpp LABELS hardware
               SOURCES rig_rehearsal_test.cpp)
target_compile_definitions(cdcr_rig_rehearsal_tests PRIVATE
  CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CDCR_BINARY_DIR="${CMAKE_BINARY_DIR}"
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml"
  CDCR_LAUNCH_EXE="$<TARGET_FILE:cdcr-launch>")
# The launcher finds the processes of the launch file beside itself.
add_dependencies(cdcr_rig_rehearsal_tests cdcr-launch cdcr-innfos-emulator cdcr-mti-emulator cdcr-motor-bridge
                 cdcr-imu-driver cdcr-imu-estimator)
