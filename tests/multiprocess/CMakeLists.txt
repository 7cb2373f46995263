# Multi-process tests (issue 3, "Done when"): the REAL service executables, started with
# cdcr::launch's ProcessGroup on a domain of their own per test (40-59), observed from the test process
# over DDS. A service whose target does not exist yet makes the tests that need it skip (not fail).
set(cdcr_mp_definitions
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml"
  CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CDCR_MP_LOG_DIR="${CMAKE_BINARY_DIR}/multiprocess-logs")  # per test, per process: kept for the post-mortem
set(cdcr_mp_dependencies)
foreach(pair "cdcr-plant:PLANT" "cdcr-motor-bridge:MOTOR_BRIDGE" "cdcr-imu-estimator:IMU_ESTIMATOR"
             "cdcr-controller:CONTROLLER" "cdcr-supervisor:SUPERVISOR" "cdcr-recorder:RECORDER"
             "cdcr-sim:SIM" "cdcr-launch:LAUNCH")
  string(REPLACE ":" ";" pair "${pair}")
  list(GET pair 0 exe_target)
  list(GET pair 1 macro)
  if(TARGET ${exe_target})
    list(APPEND cdcr_mp_definitions CDCR_${macro}_EXE="$<TARGET_FILE:${exe_target}>")
    list(APPEND cdcr_mp_dependencies ${exe_target})
  endif()
endforeach()

set(cdcr_mp_libs cdcr::launch cdcr::services nlohmann_json::nlohmann_json)
if(TARGET cdcr_study)
  # The offline result the distributed loop is compared with (same controller, trajectory, feedback).
  list(APPEND cdcr_mp_libs cdcr::study)
  list(APPEND cdcr_mp_definitions CDCR_HAVE_STUDY=1)
endif()

cdcr_add_tests(cdcr_multiprocess_tests SERIAL LIBS ${cdcr_mp_libs} LABELS multiprocess
               SOURCES multiprocess_test.cpp ${PROJECT_SOURCE_DIR}/services/test/shm_tracker.cpp)
target_compile_definitions(cdcr_multiprocess_tests PRIVATE ${cdcr_mp_definitions})
if(cdcr_mp_dependencies)
  add_dependencies(cdcr_multiprocess_tests ${cdcr_mp_dependencies})
endif()
