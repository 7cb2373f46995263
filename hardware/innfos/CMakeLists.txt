# INNFOS QDD actuators (docs/hardware_motors.md): the CAN codec, the ECB Ethernet framing, the SocketCAN and
# ECB UDP transports, MotorGroup (the motor bridge's hardware backend API) and a device emulator.
find_package(Threads REQUIRED)

add_library(cdcr_innfos
  innfos_protocol.cpp
  ecb_frame.cpp
  transport.cpp
  motor_group.cpp
)
add_library(cdcr::innfos ALIAS cdcr_innfos)
target_include_directories(cdcr_innfos PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_innfos PUBLIC cdcr::config spdlog::spdlog)

add_library(cdcr_innfos_emulator emulator.cpp)
add_library(cdcr::innfos_emulator ALIAS cdcr_innfos_emulator)
target_link_libraries(cdcr_innfos_emulator PUBLIC cdcr::innfos Threads::Threads)

add_executable(cdcr-innfos-emulator emulator_main.cpp)
target_link_libraries(cdcr-innfos-emulator PRIVATE cdcr::innfos_emulator CLI11::CLI11)

add_executable(cdcr-motor-tool motor_tool_main.cpp)
target_link_libraries(cdcr-motor-tool PRIVATE cdcr::innfos CLI11::CLI11)

cdcr_add_tests(cdcr_innfos_tests LIBS cdcr::innfos cdcr::innfos_emulator LABELS hardware
               SOURCES test/protocol_test.cpp test/motor_group_test.cpp test/socketcan_test.cpp)
