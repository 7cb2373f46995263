# Xsens MTi over Xbus (docs/hardware_imu.md): framing, MTData2, configuration messages, the serial
# port and the device session. No DDS here; the DDS service is hardware/imu_driver.
add_library(cdcr_xbus
  xbus.cpp
  mtdata2.cpp
  messages.cpp
  serial_port.cpp
  mti_device.cpp
)
add_library(cdcr::xbus ALIAS cdcr_xbus)
target_include_directories(cdcr_xbus PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_xbus PUBLIC spdlog::spdlog)

# The fake MTi on a pty: the tests' device and the cdcr-mti-emulator tool.
add_library(cdcr_mti_emulator emulator/mti_emulator.cpp)
add_library(cdcr::mti_emulator ALIAS cdcr_mti_emulator)
target_link_libraries(cdcr_mti_emulator PUBLIC cdcr::xbus)

add_executable(cdcr-mti-emulator emulator_main.cpp)
target_link_libraries(cdcr-mti-emulator PRIVATE cdcr::mti_emulator cdcr::config CLI11::CLI11 spdlog::spdlog)

cdcr_add_tests(cdcr_xbus_tests LIBS cdcr::xbus LABELS hardware
               SOURCES test/xbus_test.cpp test/mtdata2_test.cpp)
cdcr_add_tests(cdcr_xbus_pty_tests LIBS cdcr::mti_emulator LABELS hardware SOURCES test/pty_test.cpp)

# Fuzzing. The corpus replay always runs (g++, the same LLVMFuzzerTestOneInput, a replay main);
# the libFuzzer build needs clang++ with its fuzzer runtime (Debian: clang, libclang-rt-14-dev).
set(xbus_fuzz_sources ${CMAKE_CURRENT_SOURCE_DIR}/xbus.cpp ${CMAKE_CURRENT_SOURCE_DIR}/mtdata2.cpp
                      ${CMAKE_CURRENT_SOURCE_DIR}/messages.cpp ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/xbus_fuzz.cpp)
set(xbus_corpus ${CMAKE_CURRENT_SOURCE_DIR}/test/corpus)
add_executable(cdcr_xbus_corpus_replay fuzz/replay_main.cpp fuzz/xbus_fuzz.cpp)
target_link_libraries(cdcr_xbus_corpus_replay PRIVATE cdcr::xbus)
set_target_properties(cdcr_xbus_corpus_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME xbus_corpus_replay COMMAND cdcr_xbus_corpus_replay ${xbus_corpus})
set_tests_properties(xbus_corpus_replay PROPERTIES LABELS hardware PASS_REGULAR_EXPRESSION "replayed [1-9]")

find_program(CDCR_CLANGXX NAMES clang++ clang++-14)
set(CDCR_XBUS_LIBFUZZER OFF)
if(CDCR_CLANGXX)
  set(probe_dir ${CMAKE_CURRENT_BINARY_DIR}/fuzz_probe)
  file(MAKE_DIRECTORY ${probe_dir})
  file(WRITE ${probe_dir}/probe.cpp
       "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
  execute_process(COMMAND ${CDCR_CLANGXX} -fsanitize=fuzzer,address,undefined ${probe_dir}/probe.cpp -o ${probe_dir}/probe
                  RESULT_VARIABLE probe_result OUTPUT_QUIET ERROR_QUIET)
  if(probe_result EQUAL 0)
    set(CDCR_XBUS_LIBFUZZER ON)
  endif()
endif()
if(CDCR_XBUS_LIBFUZZER)
  message(STATUS "xbus: libFuzzer target with ${CDCR_CLANGXX}")
  set(fuzzer ${CMAKE_BINARY_DIR}/tests/cdcr_xbus_fuzzer)
  add_custom_command(OUTPUT ${fuzzer}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/tests
    COMMAND ${CDCR_CLANGXX} -std=c++20 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined
            -fno-sanitize-recover=undefined -I${PROJECT_SOURCE_DIR} ${xbus_fuzz_sources} -o ${fuzzer}
    DEPENDS ${xbus_fuzz_sources} ${CMAKE_CURRENT_SOURCE_DIR}/xbus.hpp ${CMAKE_CURRENT_SOURCE_DIR}/mtdata2.hpp
            ${CMAKE_CURRENT_SOURCE_DIR}/messages.hpp
    COMMENT "clang++ libFuzzer build of the Xbus parser")
  add_custom_target(cdcr_xbus_fuzzer ALL DEPENDS ${fuzzer})
  # New inputs go to a scratch directory of the build, never into the committed corpus.
  set(scratch ${CMAKE_CURRENT_BINARY_DIR}/fuzz_scratch)
  add_test(NAME xbus_libfuzzer_short
           COMMAND sh -c "rm -rf '${scratch}' && mkdir -p '${scratch}' && exec '${fuzzer}' -max_total_time=10 -seed=1 -timeout=5 -rss_limit_mb=1024 -artifact_prefix='${CMAKE_CURRENT_BINARY_DIR}/' '${scratch}' '${xbus_corpus}'")
  set_tests_properties(xbus_libfuzzer_short PROPERTIES LABELS hardware TIMEOUT 60)
else()
  message(STATUS "xbus: no clang++ with the libFuzzer runtime: only the corpus replay test")
endif()
