# What every component shares below the DDS layer (the drivers in hardware/ included): the YAML
# configuration reader, the exit-code convention and a main()'s frame, the command-line number checks, the monotonic clock and the loop's log rate
# limit. Links no DDS.
add_library(cdcr_config config.cpp archive.cpp cli_main.cpp)
add_library(cdcr::config ALIAS cdcr_config)
target_include_directories(cdcr_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_config PUBLIC yaml-cpp CLI11::CLI11 PRIVATE spdlog::spdlog)

cdcr_add_tests(cdcr_config_tests LIBS cdcr::config SOURCES test/config_test.cpp test/archive_test.cpp)
target_compile_definitions(cdcr_config_tests PRIVATE CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
