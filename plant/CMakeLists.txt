# Owned by the component's author; lists only files that exist.
add_library(cdcr_plant
  plant.cpp
  plant_dynamics.cpp
  plant_params.cpp
  modes.cpp
)
add_library(cdcr::plant ALIAS cdcr_plant)
target_include_directories(cdcr_plant PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_plant PUBLIC Eigen3::Eigen)

# The modes of the linearised plant (docs/plant.md). Installed here: the top-level install list
# names the other executables.
add_executable(cdcr-plant-modes modes_main.cpp)
target_link_libraries(cdcr-plant-modes PRIVATE cdcr::plant cdcr::config CLI11::CLI11)
include(GNUInstallDirs)
install(TARGETS cdcr-plant-modes RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

cdcr_add_tests(cdcr_plant_tests LIBS cdcr::plant cdcr::config
  SOURCES test/plant_params_test.cpp test/plant_physics_test.cpp test/plant_sensors_test.cpp
          test/plant_modes_test.cpp test/plant_legacy_test.cpp
          ${PROJECT_SOURCE_DIR}/tests/support/malloc_counter.cpp)
cdcr_add_tests(cdcr_plant_reach_tests LIBS cdcr::plant SOURCES test/plant_reach_test.cpp)
