# cdcr-imu-driver (docs/hardware_imu.md): the MTi over Xbus (hardware/xbus) -> rig/imu_raw.
add_library(cdcr_imu_driver
  imu_driver_config.cpp
  imu_driver_logic.cpp
  imu_driver_service.cpp
)
add_library(cdcr::imu_driver ALIAS cdcr_imu_driver)
target_include_directories(cdcr_imu_driver PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cdcr_imu_driver PUBLIC cdcr::xbus cdcr::services spdlog::spdlog Eigen3::Eigen)

add_executable(cdcr-imu-driver main.cpp)
target_link_libraries(cdcr-imu-driver PRIVATE cdcr::imu_driver CLI11::CLI11)

cdcr_add_tests(cdcr_imu_driver_tests LIBS cdcr::imu_driver LABELS hardware SOURCES test/imu_driver_logic_test.cpp)
target_compile_definitions(cdcr_imu_driver_tests PRIVATE
  CDCR_IMU_DRIVER_YAML="${PROJECT_SOURCE_DIR}/deploy/config/imu_driver.yaml")
# In-process DDS test on domains 80-84 (this folder's), with the fake MTi on a pty.
cdcr_add_tests(cdcr_imu_driver_dds_tests SERIAL LIBS cdcr::imu_driver cdcr::mti_emulator LABELS hardware
               SOURCES test/imu_driver_dds_test.cpp)
target_compile_definitions(cdcr_imu_driver_dds_tests PRIVATE
  CDCR_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/cdcr_qos.xml")
