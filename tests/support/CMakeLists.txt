# The multi-process test harness (tests/support/harness.hpp): the real service executables, found
# through compile definitions set here, started with cdcr::launch's ProcessGroup. A service whose target
# does not exist leaves its path nullptr: the tests that need it skip (REQUIRE_SERVICES).
set(harness_definitions
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml"
  CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CDCR_MP_LOG_DIR="${CMAKE_BINARY_DIR}/multiprocess-logs")  # per test, per process: kept for the post-mortem
set(harness_dependencies)
foreach(pair "cdcr-plant:PLANT" "cdcr-motor-bridge:MOTOR_BRIDGE" "cdcr-imu-estimator:IMU_ESTIMATOR"
             "cdcr-controller:CONTROLLER" "cdcr-supervisor:SUPERVISOR" "cdcr-recorder:RECORDER"
             "cdcr-sim:SIM" "cdcr-launch:LAUNCH")
  string(REPLACE ":" ";" pair "${pair}")
  list(GET pair 0 exe_target)
  list(GET pair 1 macro)
  if(TARGET ${exe_target})
    list(APPEND harness_definitions CDCR_${macro}_EXE="$<TARGET_FILE:${exe_target}>")
    list(APPEND harness_dependencies ${exe_target})
  else()
    list(APPEND harness_definitions CDCR_${macro}_EXE="")
  endif()
endforeach()
set(CDCR_HARNESS_DEPENDENCIES ${harness_dependencies} CACHE INTERNAL "executables the harness tests run")

add_library(cdcr_test_harness STATIC harness.cpp ${PROJECT_SOURCE_DIR}/services/test/shm_tracker.cpp)
add_library(cdcr::test_harness ALIAS cdcr_test_harness)
target_link_libraries(cdcr_test_harness PUBLIC cdcr::launch cdcr::services nlohmann_json::nlohmann_json GTest::gtest)
target_compile_definitions(cdcr_test_harness PUBLIC ${harness_definitions})
if(TARGET cdcr_study)
  # The offline result a distributed loop is compared with (same controller, trajectory, feedback).
  target_link_libraries(cdcr_test_harness PRIVATE cdcr::study)
  target_compile_definitions(cdcr_test_harness PRIVATE CDCR_HAVE_STUDY=1)
endif()

# cdcr_harness_test(NAME LABEL SOURCES...): a SERIAL GoogleTest executable on the harness that is rebuilt
# with, and runs, the current service executables.
function(cdcr_harness_test name label)
  cdcr_add_tests(${name} SERIAL LIBS cdcr::test_harness LABELS ${label} SOURCES ${ARGN})
  if(CDCR_HARNESS_DEPENDENCIES)
    add_dependencies(${name} ${CDCR_HARNESS_DEPENDENCIES})
  endif()
endfunction()

# The MCAP format's reference reader (@mcap/core under node, tests/mcap) for the tests that check our
# recordings with it.
find_program(NODE_EXECUTABLE node)   # tools/setup.sh installs nodejs; without it those tests fail, saying so
if(NOT NODE_EXECUTABLE)
  set(NODE_EXECUTABLE "")
endif()
add_library(cdcr_test_mcap_reference STATIC mcap_reference.cpp)
add_library(cdcr::test_mcap_reference ALIAS cdcr_test_mcap_reference)
target_link_libraries(cdcr_test_mcap_reference PUBLIC nlohmann_json::nlohmann_json GTest::gtest)
target_include_directories(cdcr_test_mcap_reference PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(cdcr_test_mcap_reference PRIVATE
  CDCR_NODE="${NODE_EXECUTABLE}" CDCR_MCAP_CHECK_DIR="${PROJECT_SOURCE_DIR}/tests/mcap"
  CDCR_ROS2_MSG_DIR="${CDCR_ROS2_MSG_DIR}")
add_dependencies(cdcr_test_mcap_reference cdcr_ros2_msgs)   # the .msg files check_decode.mjs reads
