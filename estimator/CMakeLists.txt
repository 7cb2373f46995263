# Owned by the component's author; lists only files that exist.
add_library(cdcr_estimator
  tip_ekf.cpp
  collocated_feedback.cpp
)
add_library(cdcr::estimator ALIAS cdcr_estimator)
target_include_directories(cdcr_estimator PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_estimator PUBLIC cdcr::model Eigen3::Eigen PRIVATE spdlog::spdlog)

cdcr_add_tests(cdcr_estimator_tests LIBS cdcr::estimator cdcr::config
               SOURCES test/tip_ekf_test.cpp test/tip_ekf_alloc_test.cpp test/ekf_params_test.cpp test/collocated_feedback_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/malloc_counter.cpp)
target_compile_definitions(cdcr_estimator_tests PRIVATE CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
