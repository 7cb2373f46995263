# Owned by the component's author; lists only files that exist.
add_library(cdcr_supervisor
  trajectory.cpp
)
add_library(cdcr::supervisor ALIAS cdcr_supervisor)
target_include_directories(cdcr_supervisor PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_supervisor PUBLIC cdcr::model Eigen3::Eigen)

cdcr_add_tests(cdcr_supervisor_tests LIBS cdcr::supervisor SOURCES test/trajectory_test.cpp)
target_compile_definitions(cdcr_supervisor_tests PRIVATE CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
