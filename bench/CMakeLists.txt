# cdcr-bench: Google Benchmark (Debian's libbenchmark-dev) for the hot paths; see docs/performance.md.
find_package(benchmark REQUIRED)
add_library(cdcr_bench micro_benchmarks.cpp ${PROJECT_SOURCE_DIR}/estimator/test/malloc_counter.cpp)
add_library(cdcr::bench ALIAS cdcr_bench)
target_include_directories(cdcr_bench PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_bench PUBLIC benchmark::benchmark PRIVATE cdcr::controller cdcr::estimator cdcr::plant
                      cdcr::services fastrtps)

add_executable(cdcr-bench main.cpp)
target_link_libraries(cdcr-bench PRIVATE cdcr::bench CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
# The benchmarks must keep running (and keep proving "no allocation") in CI: a quick pass.
add_test(NAME cdcr_bench_quick COMMAND cdcr-bench --quick --json ${CMAKE_BINARY_DIR}/bench_quick.json)
set_tests_properties(cdcr_bench_quick PROPERTIES LABELS bench TIMEOUT 300)
