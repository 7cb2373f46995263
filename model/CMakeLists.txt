add_library(cdcr_model
  nominal_model.cpp
)
add_library(cdcr::model ALIAS cdcr_model)
target_include_directories(cdcr_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_model PUBLIC Eigen3::Eigen)

cdcr_add_tests(cdcr_model_tests LIBS cdcr::model cdcr::config SOURCES test/nominal_model_test.cpp)
