# cdcr-motor-bridge (docs/services.md): decisions in BridgeLogic (no DDS), the DDS side in
# MotorBridgeService, main.cpp only parses options.
# cdcr::bridge_logic (bridge_logic.cpp, DDS-free) is defined in the top-level CMakeLists.txt.
add_library(cdcr_motor_bridge
  bridge_config.cpp
  motor_bridge_service.cpp
  motor_bridge_hardware.cpp
)
add_library(cdcr::motor_bridge ALIAS cdcr_motor_bridge)
target_include_directories(cdcr_motor_bridge PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_motor_bridge PUBLIC cdcr::bridge_logic cdcr::services cdcr::model cdcr::innfos spdlog::spdlog)

add_executable(cdcr-motor-bridge main.cpp)
target_link_libraries(cdcr-motor-bridge PRIVATE cdcr::motor_bridge CLI11::CLI11)

cdcr_add_tests(cdcr_motor_bridge_logic_tests LIBS cdcr::motor_bridge SOURCES test/bridge_logic_test.cpp test/bridge_config_test.cpp)
target_compile_definitions(cdcr_motor_bridge_logic_tests PRIVATE
  CDCR_MOTOR_BRIDGE_YAML="${PROJECT_SOURCE_DIR}/deploy/config/motor_bridge.yaml")
# The failsafe on the simulated robot: the offline study's closed loop with the bridge's logic.
cdcr_add_tests(cdcr_motor_bridge_failsafe_tests LIBS cdcr::motor_bridge cdcr::study SOURCES test/failsafe_test.cpp
               LABELS study)
target_compile_definitions(cdcr_motor_bridge_failsafe_tests PRIVATE
  CDCR_SYSTEM_YAML="${PROJECT_SOURCE_DIR}/deploy/config/system.yaml")
# In-process DDS tests: the project's QoS file turns intraprocess delivery off (Fast DDS#3115).
set(test_qos_file ${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml)
cdcr_add_tests(cdcr_motor_bridge_dds_tests SERIAL LIBS cdcr::motor_bridge LABELS dds
               SOURCES test/motor_bridge_dds_test.cpp)
target_compile_definitions(cdcr_motor_bridge_dds_tests PRIVATE
  CDCR_QOS_FILE="${test_qos_file}"
  CDCR_MOTOR_BRIDGE_YAML="${PROJECT_SOURCE_DIR}/deploy/config/motor_bridge.yaml")
# Backend hardware against the INNFOS drive emulator (UDP loopback) and a DDS peer.
cdcr_add_tests(cdcr_motor_bridge_hardware_tests SERIAL LIBS cdcr::motor_bridge cdcr::innfos_emulator LABELS hardware
               SOURCES test/motor_bridge_hardware_test.cpp)
target_compile_definitions(cdcr_motor_bridge_hardware_tests PRIVATE
  CDCR_QOS_FILE="${test_qos_file}"
  CDCR_MOTOR_BRIDGE_YAML="${PROJECT_SOURCE_DIR}/deploy/config/motor_bridge.yaml")
