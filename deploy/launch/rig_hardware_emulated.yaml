# A rehearsal of deploy/launch/rig_hardware.yaml without the devices (docs/hardware.md): the INNFOS
# drive emulator on UDP loopback plays the ECB gateway and four drives, the MTi emulator plays the
# IMU on a pseudo-terminal; the motor bridge (backend hardware), the IMU driver and the estimator
# are the rig's, with deploy/config/rig_hardware_emulated.yaml. One host, default participant profile.
#
#   build/bin/cdcr-launch deploy/launch/rig_hardware_emulated.yaml [--domain D]
#
# The test tests/hardware/rig_rehearsal_test.cpp runs it and checks the data path.

environment:
  CDCR_CLOCK: wall

stop_grace_s: 5

processes:
  - name: innfos_emulator
    command: cdcr-innfos-emulator
    args: [--port, "47000", --addresses, "1,2,3,4"]
    ready: "drives on udp"
    ready_timeout_s: 10
  - name: mti_emulator
    command: cdcr-mti-emulator
    args: [--link, /tmp/cdcr-mti-emulated]
    ready: "MTi emulator on"
    ready_timeout_s: 10
  - name: motor_bridge
    command: cdcr-motor-bridge
    args: [--config, "{launch_dir}/../config/rig_hardware_emulated.yaml"]
    ready: "drives enabled in current mode"
    ready_timeout_s: 10
  - name: imu_driver
    command: cdcr-imu-driver
    args: [--config, "{launch_dir}/../config/rig_hardware_emulated.yaml"]
  - name: imu_estimator
    command: cdcr-imu-estimator
    args: [--config, "{launch_dir}/../config/rig_hardware_emulated.yaml"]
