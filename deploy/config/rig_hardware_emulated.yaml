# deploy/config/rig_hardware.yaml pointed at the emulators (deploy/launch/rig_hardware_emulated.yaml):
# the ECB gateway on loopback, the MTi on a pseudo-terminal. The other values are rig_hardware.yaml's.
# No pretension: the emulated drives have no cable to hold, a constant current would spin them up
# (and the estimator would see the cables wind in at centimetres a second).
motor_bridge:
  backend: hardware
  period_s: 0.0025
  pretension_N: 0.0
  hardware:
    transport: udp
    gateway_host: 127.0.0.1
    gateway_port: 47000        # cdcr-innfos-emulator --port 47000
    addresses: [1, 2, 3, 4]
    feedback_period_s: 0.005

imu_driver:
  device: /tmp/cdcr-mti-emulated   # cdcr-mti-emulator --link /tmp/cdcr-mti-emulated
  baud_rate: 921600
  output_rate_hz: 400
