# The real rig (docs/hardware.md): the sections the rig computer's services read when the drives and
# the MTi-630 are real. Passed to every process of deploy/launch/rig_hardware.yaml; each service reads
# its own sections (missing keys keep the code defaults of deploy/config/*.yaml).
#
# EDIT BEFORE THE FIRST RUN (docs/hardware.md, bring-up): gateway_host, addresses, direction,
# zero_position_rev (from `cdcr-motor-tool read` at the rest pose), device (the MTi's serial port).

motor_bridge:
  backend: hardware
  # 400 Hz: the MTi-630's orientation output rate (imu_driver.output_rate_hz), so that every cycle
  # k has a fresh IMU sample for the estimator (docs/hardware_imu.md, "cycles"). The controllers and
  # the supervisor take the period from consecutive motor_state stamps.
  period_s: 0.0025
  torque_limit_Nm: 6.0         # N m, output side (the paper's limit; the NU80-6's nominal is 6.6)
  failsafe:                    # the defaults' hold of the pose and slow relax (docs/services.md)
    hold_s: 0.5
    ramp_s: 20.0
    # The spring's stiffness and damping (the defaults) were measured stable on the simulated robot
    # at 1 kHz, not at this file's period_s nor on the drives: try them on the rig before relying on them.
  hardware:
    transport: udp             # udp: the ECB Ethernet gateway; socketcan: a CAN adapter (can_interface)
    gateway_host: 192.168.1.30 # ECB factory address; the rig computer needs an address in 192.168.1.0/24
    gateway_port: 2000
    can_interface: can0        # transport socketcan only (ip link set can0 up type can bitrate 1000000)
    addresses: [1, 2, 3, 4]    # device ids of cables 0..3 (cable c at 90 c degrees, model/types.hpp order)
    direction: [1, 1, 1, 1]    # +1/-1 per cable: positive output angle winds the cable in (bring-up step 3)
    zero_position_rev: [0.0, 0.0, 0.0, 0.0]   # device revolutions at the rest pose (bring-up step 4)
    gear_ratio: 6.0            # device revolutions per output revolution (unverified, docs/hardware_motors.md)
    torque_constant_Nm_per_A: 0.6   # output side (QDD-NU80-6 page)
    max_current_A: 10.0        # A, = 6 N m / 0.6 N m/A: the drive-side clamp matches torque_limit_Nm
    # Reads (position, speed, current of four drives, request + reply each) every second cycle: with
    # the setpoints of every cycle ~0.6 Mbit/s of the 1 Mbit/s CAN bus behind the gateway; reads every
    # cycle would need ~1 Mbit/s at 400 Hz (docs/hardware_motors.md, "Bus budget").
    feedback_period_s: 0.005
    heartbeat_period_s: 0.05
    heartbeat_timeout_s: 0.2   # a drive silent this long is a drive fault (the supervisor faults)
    alarm_poll_period_s: 0.1

imu_driver:
  device: /dev/ttyUSB0         # better a /dev/serial/by-id/... path (stable across replugs)
  baud_rate: 921600            # must equal the MTi's own setting (factory 115200: set it with MT Manager)
  output_rate_hz: 400
  reconnect_period_s: 1.0
  read_timeout_s: 0.5
  mounting:                    # MEASURE AT BRING-UP (docs/hardware.md, step 2); w x y z
    q_WE: [1.0, 0.0, 0.0, 0.0] # ENU -> the base frame W (x_W towards cable 0)
    q_BS: [1.0, 0.0, 0.0, 0.0] # the MTi's case axes -> the tip disk frame B
