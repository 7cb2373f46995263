add_library(cdcr_study
  study_config.cpp
  estimation_study.cpp
  metrics.cpp
  closed_loop.cpp
  nominal_plant.cpp
  report.cpp
  study_app.cpp
  recording_report.cpp
)
add_library(cdcr::study ALIAS cdcr_study)
target_include_directories(cdcr_study PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_study PUBLIC cdcr::plant cdcr::bridge_logic cdcr::controller cdcr::estimator cdcr::supervisor cdcr::recorder
                      spdlog::spdlog nlohmann_json::nlohmann_json)

add_executable(cdcr-sim main.cpp)
target_link_libraries(cdcr-sim PRIVATE cdcr::study CLI11::CLI11)

cdcr_add_tests(cdcr_study_tests LIBS cdcr::study SOURCES test/metrics_test.cpp test/config_test.cpp test/study_test.cpp test/recording_report_test.cpp
               test/nominal_plant_test.cpp test/paper_setting_test.cpp test/steel_preset_test.cpp test/estimation_test.cpp LABELS study)
target_compile_definitions(cdcr_study_tests PRIVATE CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_test(NAME cdcr_sim_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/cli_test.sh $<TARGET_FILE:cdcr-sim>)
set_tests_properties(cdcr_sim_cli PROPERTIES LABELS "study;cli" TIMEOUT 300)
# docs/study.md quotes cdcr-sim's tables: the page must equal what update_study_doc.py would write.
add_test(NAME cdcr_study_doc COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/update_study_doc.py --check
         --sim $<TARGET_FILE:cdcr-sim> --doc ${PROJECT_SOURCE_DIR}/docs/study.md)
set_tests_properties(cdcr_study_doc PROPERTIES LABELS study TIMEOUT 300)
