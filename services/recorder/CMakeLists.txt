# cdcr-recorder and the recording format (read back by tools/sim's --recording).
add_library(cdcr_recorder recording.cpp recorder.cpp)
add_library(cdcr::recorder ALIAS cdcr_recorder)
target_include_directories(cdcr_recorder PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_recorder PUBLIC cdcr::services PRIVATE spdlog::spdlog)

add_executable(cdcr-recorder main.cpp)
target_link_libraries(cdcr-recorder PRIVATE cdcr::recorder CLI11::CLI11)

cdcr_add_tests(cdcr_recorder_tests SERIAL LIBS cdcr::recorder LABELS dds SOURCES test/recorder_test.cpp)
target_compile_definitions(cdcr_recorder_tests PRIVATE
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml")
