# Tracking controllers (TSMC, FNITSMC, ANN-FNITSMC, PID) and the tension allocation (the section 4.1
# estimation study is the offline study's: tools/sim). Owned by the controller's author; lists only files that exist.
add_library(cdcr_controller
  controller.cpp
  controller_params.cpp
  fnitsmc.cpp
  nominal_dynamics.cpp
  pid.cpp
  task_space_controller.cpp
  tension_allocator.cpp
  tsmc.cpp
)
add_library(cdcr::controller ALIAS cdcr_controller)
target_include_directories(cdcr_controller PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_controller PUBLIC cdcr::model Eigen3::Eigen)

cdcr_add_tests(cdcr_controller_tests LIBS cdcr::controller cdcr::config
  SOURCES
    test/allocation_test.cpp
    test/anti_windup_test.cpp
    test/closed_loop_test.cpp
    test/config_test.cpp
    test/controller_test.cpp
    test/nominal_dynamics_test.cpp
    test/rbf_network_test.cpp
    test/reading_test.cpp
    test/sliding_math_test.cpp)
# Interposes malloc to count allocations (tests/support/malloc_counter.hpp): kept out of the other tests' binary.
cdcr_add_tests(cdcr_controller_rt_tests LIBS cdcr::controller SOURCES test/no_alloc_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/malloc_counter.cpp)
# Profiling driver for callgrind (a fixed number of updates; not a test, not installed).
add_executable(cdcr-controller-profile test/update_profile.cpp)
target_link_libraries(cdcr-controller-profile PRIVATE cdcr::controller)
