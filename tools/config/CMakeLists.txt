# cdcr-presets: the default presets and system.yaml from the code's declarations (config/archive.hpp).
add_executable(cdcr-presets presets_main.cpp)
target_link_libraries(cdcr-presets PRIVATE cdcr::plant_service cdcr::controller_service cdcr::estimator_service
                                           cdcr::motor_bridge CLI11::CLI11)
add_test(NAME ConfigPresets.EveryDefaultPresetAndTheSystemFileAreTheCodesPrint
         COMMAND cdcr-presets --check --dir ${PROJECT_SOURCE_DIR}/deploy/config)
set_tests_properties(ConfigPresets.EveryDefaultPresetAndTheSystemFileAreTheCodesPrint PROPERTIES LABELS unit)
