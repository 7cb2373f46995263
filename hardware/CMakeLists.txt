# Real-hardware backends (issue 6, docs/hardware.md): the Xsens MTi over Xbus and its DDS driver, the
# INNFOS QDD drives over CAN / the ECB gateway (linked by the motor bridge's hardware backend).
add_subdirectory(xbus)
add_subdirectory(imu_driver)
add_subdirectory(innfos)
