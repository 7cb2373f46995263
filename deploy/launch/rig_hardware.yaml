# The rig computer with the real hardware (docs/hardware.md): the discovery server, the motor bridge
# driving the four INNFOS drives (backend hardware: it numbers the cycles), the MTi-630 driver and
# the IMU estimator. No plant. The workstation side is deploy/launch/workstation.yaml, unchanged.
#
#   CDCR_QOS_HOST_FILE=deploy/hosts/lab/rig.xml build/bin/cdcr-launch deploy/launch/rig_hardware.yaml
#
# Before the first run: docs/hardware.md, "Bring-up" (addresses, directions, zeros in
# deploy/config/rig_hardware.yaml). Wall clock only (the bridge refuses lockstep with hardware).
# The bridge is not restarted when it ends: its drives are disabled then, and a restart would
# enable them again without an operator; the IMU driver reconnects to the device by itself and is
# restarted only when the process fails.

environment:
  CDCR_CLOCK: wall
  CDCR_QOS_PROFILE: cdcr_net_ds

stop_grace_s: 5

processes:
  - name: discovery_server
    command: bash
    args: [-c, 'exec fast-discovery-server -x "cdcr_discovery_server@${CDCR_QOS_HOST_FILE:?CDCR_QOS_HOST_FILE must name the rig host profile file (deploy/hosts/lab/rig.xml or make_host_profiles.sh output)}"']
    ready: "Server is running"
    ready_timeout_s: 10
    restart: on-failure
    max_restarts: 5
    delay_s: 1.0
  - name: motor_bridge
    command: cdcr-motor-bridge
    args: [--config, "{launch_dir}/../config/rig_hardware.yaml", --identity, motor_bridge]
    ready: "drives enabled in current mode"
    ready_timeout_s: 10
  - name: imu_driver
    command: cdcr-imu-driver
    args: [--config, "{launch_dir}/../config/rig_hardware.yaml", --identity, imu_driver]
    restart: on-failure
    max_restarts: 5
    delay_s: 1.0
  - name: imu_estimator
    command: cdcr-imu-estimator
    args: [--config, "{launch_dir}/../config/rig_hardware.yaml", --identity, imu_estimator]
    restart: on-failure
    max_restarts: 5
    delay_s: 0.5
