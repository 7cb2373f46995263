# cdcr-motor-bridge (motor_bridge/, docs/services.md). Every value here is the code default
# (motor_bridge/bridge_logic.hpp, bridge_config.hpp). SI units.
motor_bridge:               # cdcr-motor-bridge; cable length = model.rest_length_m - spool_radius_m * angle_rad
  motor_efficiency: 0.9     # torque = tension * spool_radius_m / motor_efficiency [0.05, 1.0]
  torque_limit_Nm: 6.0      # N m, output side; beyond it the setpoint is clamped and counted [0.001, 19.8]
  max_tension_N: 360.0      # N, cable commands with a tension outside [0, max] are refused [0.001, 100000.0]
  # N per cycle an applied command may move a cable's tension (0: off; the controllers' largest step is 1.4 N:
  # this stops a forged jump) [0.0, 10000.0]
  max_tension_step_N: 10.0
  # N the highest applied tension may be above the lowest (0: off): the simulated robot diverges at 40 N on
  # one cable; the demo's largest is 12.6 N [0.0, 360.0]
  max_tension_spread_N: 20.0
  fallback_after_cycles: 3  # consecutive cycles without the applied controller's cable_cmd [1, 100000]
  # wall clock only: a command this many cycles old still counts (0 in lockstep) [0, 1000]
  command_max_age_cycles: 2
  input_timeout_s: 0.05     # s of wall time, lockstep only: give up on a cycle's cable_cmd [1.0e-4, 60.0]
  # sim: the rig/* topics of cdcr-plant; hardware: the INNFOS drives of `hardware:` (sim | hardware)
  backend: sim
  # s, backend hardware only: the bridge numbers the cycles at this period [1.0e-4, 0.1]
  period_s: 0.001
  hardware:                 # the drives (hardware/innfos/motor_group.hpp), checked with backend sim too
    # udp: the ECB Ethernet gateway; socketcan: a CAN adapter (can_interface) (udp | socketcan)
    transport: udp
    gateway_host: 192.168.1.30  # transport udp: the ECB's address (factory 192.168.1.30)
    gateway_port: 2000      # transport udp: the ECB's UDP port [1, 65535]
    can_interface: can0     # transport socketcan: the interface (bitrate 1000000)
    addresses: [1, 2, 3, 4]  # device ids of cables 0..3, distinct, 1..254
    direction: [1, 1, 1, 1]  # +1/-1 per cable: positive output angle winds the cable in
    zero_position_rev: [0.0, 0.0, 0.0, 0.0]  # device revolutions at the rest pose (cdcr-motor-tool read)
    gear_ratio: 6.0         # device revolutions per output revolution (unverified) [0.001, 1000.0]
    torque_constant_Nm_per_A: 0.6  # N m/A, output side (QDD-NU80-6: 0.6) [1.0e-4, 100.0]
    current_full_scale_A: 33.0  # A at IQ24 1.0 (the drive's current scale) [0.001, 1000.0]
    max_current_A: 10.0     # A, setpoints beyond it are clamped and counted [0.0, 33.0]
    heartbeat_period_s: 0.05  # s between heartbeats to each drive [0.001, 10.0]
    heartbeat_timeout_s: 0.2  # s, a drive silent this long is a drive fault (> period) [0.001, 60.0]
    alarm_poll_period_s: 0.1  # s between alarm reads [0.001, 60.0]
    feedback_period_s: 0.0  # s, position/speed/current reads at most this often (0: every cycle) [0.0, 1.0]
    response_timeout_s: 0.1  # s, a configuration step's reply [0.001, 10.0]
    handshake_timeout_s: 0.5  # s, the ECB handshake at open [0.001, 60.0]
  failsafe:                 # nobody commands: hold the pose, then relax it slowly (docs/services.md)
    # s of plant time: the last tensions and a spring on each cable's length [0.0, 3600.0]
    hold_s: 0.5
    ramp_s: 20.0            # s of plant time, linear: the tensions to the pretension [0.0, 3600.0]
    # N/m on a cable's length from its motor angle (0: the tensions alone) [0.0, 100000.0]
    stiffness_N_per_m: 10000.0
    damping_N_s_per_m: 100.0  # N s/m on its rate from the motor speed [0.0, 3000.0]
    max_spring_N: 10.0      # N the spring and damper add or take at most, per cable [0.0, 360.0]
    # m/s of cable: after the hold the spring's set point follows the pose no faster, also once the pretension
    # is reached [1.0e-6, 0.01]
    relax_mps: 0.001
