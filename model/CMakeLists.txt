add_library(cdcr_model
  nominal_model.cpp
  nominal_params_yaml.cpp
)
add_library(cdcr::model ALIAS cdcr_model)
target_include_directories(cdcr_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_model PUBLIC Eigen3::Eigen yaml-cpp PRIVATE cdcr::config)

cdcr_add_tests(cdcr_model_tests LIBS cdcr::model SOURCES test/nominal_model_test.cpp)
