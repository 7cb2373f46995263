# cdcr-launch: launch files -> processes (docs/services.md). The library holds no DDS: it starts,
# watches and stops processes; the services read their settings from the environment it sets.
add_library(cdcr_launch process_group.cpp launch_file.cpp launcher.cpp)
add_library(cdcr::launch ALIAS cdcr_launch)
target_include_directories(cdcr_launch PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_launch PUBLIC spdlog::spdlog PRIVATE yaml-cpp)

# main.cpp uses services/ only for the common options, exit codes and SIGINT/SIGTERM handling.
add_executable(cdcr-launch main.cpp)
target_link_libraries(cdcr-launch PRIVATE cdcr::launch cdcr::services CLI11::CLI11)

cdcr_add_tests(cdcr_launch_tests SERIAL LIBS cdcr::launch
               SOURCES test/process_group_test.cpp test/launcher_test.cpp)
add_dependencies(cdcr_launch_tests cdcr-launch)
target_compile_definitions(cdcr_launch_tests PRIVATE
  CDCR_LAUNCH_EXE="$<TARGET_FILE:cdcr-launch>"
  CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
