# Owned by the component's author; lists only files that exist.
add_library(cdcr_plant
  plant.cpp
  plant_params.cpp
)
add_library(cdcr::plant ALIAS cdcr_plant)
target_include_directories(cdcr_plant PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_plant PUBLIC Eigen3::Eigen yaml-cpp)

cdcr_add_tests(cdcr_plant_tests LIBS cdcr::plant yaml-cpp
  SOURCES test/plant_params_test.cpp test/plant_physics_test.cpp test/plant_sensors_test.cpp
          ${PROJECT_SOURCE_DIR}/tests/support/malloc_counter.cpp)
cdcr_add_tests(cdcr_plant_reach_tests LIBS cdcr::plant SOURCES test/plant_reach_test.cpp)
