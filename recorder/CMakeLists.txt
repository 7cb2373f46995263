# cdcr-recorder and the recording formats (read back by tools/sim's --recording).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)   # Debian: libzstd-dev (tools/setup.sh)

add_library(cdcr_recorder recording.cpp recorder.cpp mcap.cpp)
add_library(cdcr::recorder ALIAS cdcr_recorder)
target_include_directories(cdcr_recorder PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_recorder PUBLIC cdcr::services PRIVATE spdlog::spdlog PkgConfig::ZSTD)
# The IDL text, for the MCAP recordings' omgidl schemas (regenerated when the IDL changes). Its
# hexadecimal constants are written in decimal: Foxglove's omgidl parser (@foxglove/omgidl-parser)
# refuses `0x1`, and with it every message of the channel (tests/mcap/check_decode.mjs).
file(READ ${PROJECT_SOURCE_DIR}/idl/cdcr_msgs.idl CDCR_IDL_TEXT)
string(REGEX MATCHALL "= *0x[0-9a-fA-F]+" cdcr_idl_hex "${CDCR_IDL_TEXT}")
list(REMOVE_DUPLICATES cdcr_idl_hex)
foreach(assignment IN LISTS cdcr_idl_hex)
  string(REGEX REPLACE "^= *" "" hex "${assignment}")
  math(EXPR decimal "${hex}")
  string(REPLACE "${assignment};" "= ${decimal};" CDCR_IDL_TEXT "${CDCR_IDL_TEXT}")
endforeach()
configure_file(idl_text.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/gen/recorder/idl_text.hpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/idl/cdcr_msgs.idl)
target_include_directories(cdcr_recorder PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/gen)

add_executable(cdcr-recorder main.cpp)
target_link_libraries(cdcr-recorder PRIVATE cdcr::recorder CLI11::CLI11)

cdcr_add_tests(cdcr_recorder_tests SERIAL LIBS cdcr::recorder cdcr::test_mcap_reference LABELS dds
               SOURCES test/recorder_test.cpp)
target_compile_definitions(cdcr_recorder_tests PRIVATE
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml")

# The MCAP writer and reader; one test reads the writer's files with @mcap/core (tests/mcap, npm).
find_package(ZLIB REQUIRED)   # its crc32: an independent CRC-32 to check ours against
cdcr_add_tests(cdcr_mcap_tests LIBS cdcr::recorder cdcr::test_mcap_reference ZLIB::ZLIB nlohmann_json::nlohmann_json
               SOURCES test/mcap_test.cpp)
