# cdcr-bench: Google Benchmark (Debian's libbenchmark-dev) for the hot paths, and the closed loop of
# the real service processes (loop.cpp, started with cdcr::launch); see docs/performance.md.
find_package(benchmark REQUIRED)
add_library(cdcr_bench micro_benchmarks.cpp loop.cpp ${PROJECT_SOURCE_DIR}/tests/support/malloc_counter.cpp)
add_library(cdcr::bench ALIAS cdcr_bench)
target_include_directories(cdcr_bench PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_bench PUBLIC benchmark::benchmark PRIVATE cdcr::controller cdcr::estimator cdcr::plant
                      cdcr::services cdcr::recorder cdcr::launch nlohmann_json::nlohmann_json fastrtps)

add_executable(cdcr-bench main.cpp)
target_link_libraries(cdcr-bench PRIVATE cdcr::bench cdcr::launch CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
target_compile_definitions(cdcr-bench PRIVATE CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The loop measurement starts these from cdcr-bench's own directory (bin/): build them with it.
add_dependencies(cdcr-bench cdcr-plant cdcr-motor-bridge cdcr-imu-estimator cdcr-controller cdcr-supervisor
                 cdcr-recorder cdcr-dds-latency cdcr-sim)

# The benchmarks, the loop and the study must keep running in CI: a quick pass (domain 81), then
# check_bench_json.cmake asserts every key of the summary is there with a finite value (not the
# targets: a shared machine is noisy).
add_test(NAME cdcr_bench_quick
         COMMAND ${CMAKE_COMMAND} -DBENCH=$<TARGET_FILE:cdcr-bench> -DJSON=${CMAKE_BINARY_DIR}/bench_quick.json
                 -DWORK_DIR=${CMAKE_BINARY_DIR}/bench-quick -P ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_json.cmake)
set_tests_properties(cdcr_bench_quick PROPERTIES LABELS bench TIMEOUT 120 RUN_SERIAL TRUE)
