# The whole system in one file: every section of the presets in this folder, at the code defaults.
# Each service reads its own sections and ignores the rest, so one file can be passed to all:
#   cdcr-plant --config deploy/config/system.yaml   (and the same for every service)
# Written by cdcr-presets --write from the presets it is made of (a test checks it).

# ---- from rig.yaml ----
# The rig's physical constants that several services use, each declared once: a value here goes to
# every section named beside it (config/config.hpp, apply_rig_constants), and a section that sets one
# itself is refused. Every value here is the code default (model/rig_constants.hpp).
rig:                        # physical constants, declared once: each reaches every section that uses it
  spool_radius_m: 0.015     # m, the motors' cable spools: model, plant.motors, estimator, motor_bridge

# ---- from plant_rig.yaml ----
# Simulated rig (plant/plant_params.hpp). Every value here is the code default; the test
# PlantParams.PresetFileEqualsCodeDefaults keeps the two equal. SI units.
plant:
  substep_s: 1.0e-4         # s, fixed semi-implicit Euler substep (stable with margin at 1e-4)
  gravity_mps2: 9.81        # m/s^2 along -z of W; 0 turns gravity off
  rod:                      # rubber backbone, one elastic segment per disk gap (the paper's rig)
    length_m: 0.3           # m, total length, base plate -> last disk (rig)
    diameter_m: 0.01        # m (rig)
    youngs_modulus_Pa: 3.0e+6  # Pa, E of rubber
    shear_modulus_Pa: 1.0e+6  # Pa, G of rubber
    density_kg_per_m3: 1100.0  # kg/m^3, lumped onto the disks (mass and, in water, volume)
    shear_coefficient: 0.9  # Timoshenko kappa, solid circular section
    # Kelvin-Voigt, per relative coordinate, referred to one disk (ours: rubber is lossy)
    damping_ratio: 1.0
  disks:                    # PLA joint disks, solid cylinders, equally spaced
    count: 6                # disk k at s = k * length / count; the last one is the tip
    diameter_m: 0.06        # m
    thickness_m: 0.004      # m
    density_kg_per_m3: 1240.0  # kg/m^3, PLA
  springs:                  # support springs; the paper has 20, we use per_gap in every gap (ours)
    enabled: true           # support springs on (false: none)
    per_gap: 4              # in every gap, base -> disk 1 included (ours; the paper has 20 in all)
    radius_m: 0.024         # m, attachment radius (ours: 18 mm buckled under the spiral's compression)
    # rad (45 deg), spring j at first + j 2 pi / per_gap: between the cables
    first_angle_rad: 0.7853981633974483
    stiffness_N_per_m: 600.0  # N/m, rest length = gap length
    damping_Ns_per_m: 0.5   # N s/m
    solid_length_fraction: 0.3  # coils touch below this fraction of the gap (disk contact)
    # N/m per solid spring: full pull within ~4 mm (ours: 4e5 is unstable in air)
    contact_stiffness_N_per_m: 100000.0
    clamped: true           # clamped to both disks: shear, bending, torsion of the helix (false: axial only)
    wire_diameter_m: 9.0e-4  # m, d: music wire; G d^4 / (8 D^3 n) within 1 % of stiffness_N_per_m
    mean_coil_diameter_m: 0.01  # m, D (outer 10.9 mm)
    active_coils: 10.8      # n
    wire_youngs_modulus_Pa: 2.06e+11  # Pa, E of spring steel (ASTM A228)
    wire_shear_modulus_Pa: 7.9e+10  # Pa, G of spring steel (ASTM A228)
  cables:                   # four cables through every disk, terminated at the last one, tension only
    hole_radius_m: 0.025    # m, cable i at i * 90 deg from +x
    axial_stiffness_N: 30000.0  # N, effective EA including terminations (1 mm UHMWPE ~8e4 N)
    damping_Ns_per_m: 20.0  # N s/m on the stretch rate (explicit-integration limit ~280)
    rest_length_offset_m: 0.0  # m, free length at reset minus straight path (0 = just taut)
    friction_enabled: false  # capstan friction in every hole (off: mu is assumed, not measured)
    friction_coefficient: 0.15  # mu, UHMWPE on PLA (assumed: middle of the usual 0.1-0.2)
    friction_smoothing_speed_mps: 0.005  # m/s, v_s of tanh(v / v_s): below it the friction is viscous
  motors:                   # INNFOS QDD NU80-6, output-side model
    torque_limit_Nm: 6.0    # N m, output side; commands beyond it are clamped (paper)
    no_load_speed_radps: 31.4  # rad/s (300 rpm): no torque left in the direction of motion
    gear_ratio: 6.0         # 6:1 reduction (encoder resolution if encoder_location = motor)
    output_inertia_kg_m2: 0.001  # kg m^2, rotor (assumed 2.8e-5) x 36 + spool (ours)
    torque_time_constant_s: 0.001  # s, first-order current-loop response
    coulomb_friction_Nm: 0.01  # N m, residual after the drive's friction compensation
    friction_smoothing_radps: 0.01  # rad/s, Coulomb friction ~ tanh(omega / this)
    viscous_friction_Nms_per_rad: 0.02  # N m s/rad
    encoder_bits: 16        # counts per revolution = 2^bits, absolute multi-turn, zero at reset
    encoder_location: output  # encoder's shaft (output | motor)
    torque_noise_Nm: 0.005  # N m, white noise on the reported torque
    speed_noise_radps: 0.005  # rad/s, white noise on the reported speed
  water:                    # buoyancy, Morison drag, added mass, current
    enabled: false          # in air (false) all water effects are off
    density_kg_per_m3: 1000.0  # kg/m^3
    disk_axial_drag_coefficient: 1.2  # Cd on pi R^2 along the disk axis (flat plate)
    disk_lateral_drag_coefficient: 1.0  # Cd on 2 R thickness across the axis
    rod_drag_coefficient: 1.2  # Cd on diameter x segment length (cylinder in cross flow)
    lateral_added_mass_coefficient: 1.0  # Ca times the displaced mass (disk + lumped rod)
    axial_added_mass_coefficient: 1.0  # times (8/3) rho R^3 (potential flow, thin disk)
    rocking_added_inertia_coefficient: 1.0  # times (16/45) rho R^5 (potential flow, thin disk)
    rocking_drag_coefficient: 1.2  # Cd of the face pressure when the disk rocks
    # laminar skin friction (Stokes layer) beside the quadratic drag (false: quadratic only)
    linear_drag_enabled: true
    kinematic_viscosity_m2_per_s: 1.0e-6  # m^2/s, water at 20 C
    # rad/s, the Stokes layer's frequency: the first bending mode under water
    linear_drag_reference_frequency_radps: 4.0
    current:                # the paper's disturbance T_d: mean + amplitude sin + Ornstein-Uhlenbeck noise
      mean_mps: [0.03, 0.01, 0.0]  # m/s
      amplitude_mps: [0.02, 0.02, 0.0]  # m/s, of sin(2 pi t / period)
      period_s: 4.0         # s
      noise_sigma_mps: 0.01  # m/s, stationary sigma of the Ornstein-Uhlenbeck part
      noise_time_constant_s: 0.5  # s
  # Xsens MTi-630-like, at the tip disk centre; sigma = density / sqrt(read interval)
  imu:
    accel_noise_density_mps2_per_rtHz: 6.0e-4  # m/s^2/sqrt(Hz)
    accel_bias_sigma_mps2: 0.02  # m/s^2, constant per axis drawn at reset
    gyro_noise_density_radps_per_rtHz: 1.2e-4  # rad/s/sqrt(Hz)
    gyro_bias_sigma_radps: 0.001  # rad/s, constant per axis drawn at reset
    orientation_noise_rad: 0.005  # rad per axis, on the reported orientation

# ---- from model.yaml ----
# The controller's nominal model (model/nominal_model.hpp): ONE constant-curvature segment with axial
# compression, q = (theta_x, theta_y, L). Values are the code defaults, derived from the rig's design,
# not fitted to the plant: the plant's extra detail is part of the lumped uncertainty the paper's
# controllers must handle. SI units.
model:
  rest_length_m: 0.3        # L0, unloaded backbone length, m (ours)
  cable_radius_m: 0.025     # cable holes' distance from the axis, m (ours)
  # cable i's hole at this angle from +x about +z, rad (ours)
  cable_angle_rad: [0.0, 1.5707963267948966, 3.141592653589793, 4.71238898038469]
  # k_b, N m/rad: six gaps in series of (rubber E I / 0.05 m + four 600 N/m springs at 24 mm) (ours)
  bending_stiffness_Nm_per_rad: 0.12
  # k_a, N/m: six gaps in series of (rubber E A / 0.05 m + 4 x 600 N/m) (ours)
  axial_stiffness_N_per_m: 1185.0
  bending_damping_Nms_per_rad: 0.01  # bending damping, N m s/rad (ours)
  axial_damping_Ns_per_m: 2.0  # axial damping, N s/m (ours)
  moving_mass_kg: 0.11      # six 14 g PLA disks + the 26 g rubber rod, kg (ours)
  mass_points: 6            # n: the moving mass lumped at arc fractions k/n, k = 1..n (ours)
  net_weight_N: 1.08        # weight in air, along -z, N; buoyancy is left to the uncertainty F (ours)
  # per motor, output side: it moves with the cables (J/r^2 = 4.4 kg per cable), kg m^2 (ours)
  motor_inertia_kg_m2: 0.001
  motor_viscous_friction_Nms_per_rad: 0.02  # per motor, output side, N m s/rad (ours)

# ---- from controllers.yaml ----
# Controller preset: every gain at its default. Generated: the section below is
# `cdcr-controller --print-config`'s controllers: section (controller/controller_params.hpp declares each
# key, its default and its comment once; a test compares this file with the code).
# Units: the paper's gains are for centimetres and seconds, so lengths here are in cm where the paper
# uses cm; forces in N. "paper" = Chen, Ming, Qin, Robotica 2024, section 4; "ours" = our choice.
controllers:
  allocation:               # shared by every algorithm
    # tension floor, N (ours: cables pull, never go slack); the bridge's failsafe holds it too
    pretension_N: 2.0
    max_tension_N: 360.0    # tension ceiling, N (ours: 6 N m motor torque * 0.9 margin / 0.015 m spool)
  tsmc:                     # eq. 10, reaching law s_dot = -k_m s - k_n sgn(s)
    # weight of sig(e)^(m/n), cm^(1-m/n)/s (ours: the paper gives none; best of tools/sim/sweep.sh)
    beta1: 3.0
    beta2: 0.1              # weight of sig(e_dot)^(p/q), (cm/s)^(1-p/q) (ours)
    p: 5                    # p/q = 5/3 in (1, 2) (ours, within the paper's constraint)
    q: 3
    m: 7                    # m/n = 7/3 > p/q (ours, within the paper's constraint)
    n: 3
    k_m: 20.0               # linear reaching gain, 1/s (paper's k_m, shared for a fair comparison)
    k_n: 5.0                # switching gain, cm/s^2 (paper's k_n)
    handover_decay_s: 0.1   # time constant of the bumpless-handover offset, s (ours; TSMC has no integrator)
  fnitsmc:                  # eqs. 11-16 as design/controllers.md reads them
    phi1: 15.0              # diagonal gain on lambda1(e), 1/s^2 per cm^gamma1 (paper's "eta1 = 15")
    phi2: 15.0              # diagonal gain on lambda2(e_dot) (paper's "eta2 = 15")
    # fractional power of lambda2, in (0, 1) (paper's "lambda2 = 1/5"); gamma1 = 1/9 derived
    gamma2: 0.2
    rho1: 5.0               # smooth power of lambda1 near zero, >= 1 (paper)
    rho2: 5.0               # smooth power of lambda2 near zero (paper)
    eps1_cm: 0.1            # switch point of lambda1, cm (paper's eps1)
    eps2_cmps: 0.1          # switch point of lambda2, cm/s (paper's eps2)
    k_m: 20.0               # linear reaching gain, 1/s (paper)
    k_n: 5.0                # sigmoid reaching gain, cm/s^2 (paper)
    # width of sigmoid(s) = s/(|s|+delta), cm/s (ours: dt (k_m + k_n/delta) = 1.5 < 2 at 0.05 s)
    sigmoid_delta_cmps: 0.5
  ann-fnitsmc:              # eqs. 17-26: FNITSMC (same keys) + RBF compensation
    phi1: 15.0              # diagonal gain on lambda1(e), 1/s^2 per cm^gamma1 (paper's "eta1 = 15")
    phi2: 15.0              # diagonal gain on lambda2(e_dot) (paper's "eta2 = 15")
    # fractional power of lambda2, in (0, 1) (paper's "lambda2 = 1/5"); gamma1 = 1/9 derived
    gamma2: 0.2
    rho1: 5.0               # smooth power of lambda1 near zero, >= 1 (paper)
    rho2: 5.0               # smooth power of lambda2 near zero (paper)
    eps1_cm: 0.1            # switch point of lambda1, cm (paper's eps1)
    eps2_cmps: 0.1          # switch point of lambda2, cm/s (paper's eps2)
    k_m: 20.0               # linear reaching gain, 1/s (paper)
    k_n: 5.0                # sigmoid reaching gain, cm/s^2 (paper)
    # width of sigmoid(s) = s/(|s|+delta), cm/s (ours: dt (k_m + k_n/delta) = 1.5 < 2 at 0.05 s)
    sigmoid_delta_cmps: 0.5
    # adaptation gain of W_dot = eta_f h s^T, N/(cm/s)/s (ours: best measured on the plant; with I_hat ~ 0.3
    # .. 0.7 kg light, ~18 .. 32 kg axial the s-loop is overdamped, adaptation pole ~-0.6 .. -0.24 rad/s
    # light, ~-0.01 rad/s axial)
    eta_f: 0.005
    w_max: 2.0              # projection bound ||W||_F <= w_max, so |F_hat| <= 5.3 N (ours)
    rbf_width: 10.0         # Gaussian width delta_j, in the input's units (paper)
    rbf_centres: [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]  # every input coordinate of node j's centre (paper)
    # what the network sees: [e; e_dot] (paper) or the nominal configuration and its rate (error | state)
    rbf_input: error
    # each input coordinate is divided by this (its half-range; ones: raw)
    rbf_input_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  pid:                      # baseline: triple real pole at -4 rad/s on the nominal double integrator (ours)
    kp_per_s2: 48.0         # 3 omega^2, 1/s^2
    kd_per_s: 12.0          # 3 omega, 1/s
    ki_per_s3: 64.0         # omega^3, 1/s^3
    integral_limit_cm_s: 10.0  # anti-windup clamp of |int(e)| per axis, cm s (Ki * limit = 6.4 m/s^2)

# ---- from estimator.yaml ----
# Tip EKF (estimator/tip_ekf.hpp, EkfParams). Every field is at its default; unknown keys are an error.
estimator:                  # the tip EKF (estimator/tip_ekf.hpp)
  # white accelerometer noise, m/s^2/sqrt(Hz) (MTi-630 datasheet: 60 ug/sqrt(Hz)) (ours)
  accel_noise_density_mps2_rthz: 6.0e-4
  # accelerometer bias random walk, m/s^3/sqrt(Hz): how fast the bias may move (ours)
  accel_bias_random_walk_mps3_rthz: 1.0e-4
  # per-sample orientation error of the IMU's quaternion, rad per axis; a tilt error moves gravity sideways in
  # a_W, so it enters as extra velocity noise of about this times 9.81 m/s^2 (ours)
  orientation_noise_rad: 0.005
  # cable-length measurement noise, m, per cable: covers encoder quantization AND the nominal model's error
  # against the real robot (millimetres, up to a centimetre at large bends): raise it if the normalized
  # innovation (NIS) is persistently above 4 on the rig (ours)
  cable_length_noise_m: 0.002
  gate_chi2: 30.0           # reject a correction whose NIS (4 dof) exceeds this (p ~ 5e-6 at 30) (ours)
  initial_position_sigma_m: 0.02  # one-sigma position uncertainty after reset(), m (ours)
  initial_velocity_sigma_mps: 0.05  # one-sigma velocity uncertainty after reset(), m/s (ours)
  initial_bias_sigma_mps2: 0.05  # one-sigma accelerometer bias uncertainty after reset(), m/s^2 (ours)
  # after this many gated corrections in a row (0.1 s at 100 Hz) the next one is applied anyway: a filter that
  # rejects everything drifts and never recovers; 0: never override the gate (ours)
  max_consecutive_gated: 10
feedback:                   # what the controllers close their loop on (estimator/collocated_feedback.hpp)
  collocated: true          # false: on the absolute tip alone (the loop before docs/feedback.md) (ours)
  # tau of the slow correction (absolute tip - encoders' kinematic tip), s (ours)
  correction_time_constant_s: 0.5
  # 1: first-order low-pass; 2: with a ramp state (no lag behind a ramping mismatch) (ours)
  correction_order: 1
  max_mismatch_m: 0.03      # an absolute tip farther than this from the kinematic one is refused, m (ours)
  orientation_weight: 0.5   # fused: the orientation's share, in [0, 1] (ours)
  # the absolute tip of estimate feedback; fused: the mean of both (ours) (orientation | ekf | fused)
  absolute_source: fused

# ---- from plant_service.yaml ----
# cdcr-plant (plant/service/, docs/services.md). Every value here is the code default
# (plant/service/plant_service_config.hpp). The rig itself is the `plant:` section
# (deploy/config/plant_rig.yaml; deploy/config/system.yaml holds every section of the system).
plant_service:              # cdcr-plant (docs/services.md)
  period_s: 0.001           # s, one control cycle = one plant step (>= plant.substep_s) [1.0e-4, 1.0]
  water: true               # under water (overrides plant.water.enabled): the paper's condition
  seed: 1                   # sensor noise and water current [0, 4611686018427387904]
  lockstep:                 # --clock lockstep only (docs/services.md "Lockstep")
    # hello needed before cycle 1 (motor_bridge, imu_estimator, supervisor, controller:NAME)
    require: [motor_bridge, imu_estimator, supervisor]
    min_controllers: 1      # and at least this many controllers [0, 16]
    # s wall: a silent member is dropped, a missing torque replaced by the previous [0.001, 3600.0]
    ack_timeout_s: 2.0
  realtime_factor: 1.0      # --clock wall only: simulated seconds per wall second [0.001, 1000.0]
  # cycles: bound on the age of the sample behind an applied command (counted beyond) [0, 20]
  pipeline_delay_cycles: 2
  duration_s: 0.0           # s simulated; 0 = run until stopped, > 0: exit 0 after it (tests) [0.0, 1.0e+7]

# ---- from motor_bridge.yaml ----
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

# ---- from imu_estimator.yaml ----
# cdcr-imu-estimator (estimator/service/): its own section. Every value is the code default; unknown
# keys are an error. The service also reads `estimator:` (EKF, see estimator.yaml) and `model:` (the
# nominal model, see model.yaml) from the same file when present: put them in one system file to
# change them (missing sections keep the code defaults).
imu_estimator:              # cdcr-imu-estimator's own settings (estimator/service/imu_estimator.hpp)
  # ekf: rig/imu_raw + cdcr/motor_state through the tip EKF (the robot's way); ground_truth: sim/ground_truth
  # + white noise, to compare with the offline study's truth feedback (ekf | ground_truth)
  source: ekf
  # std of the noise on the true position (ground_truth only), m (ours) [0.0, 0.1]
  truth_position_noise_m: 2.0e-4
  # std of the noise on the true velocity (ground_truth only), m/s (ours) [0.0, 1.0]
  truth_velocity_noise_mps: 0.002
  seed: 1                   # of that noise (ours) [0, 9223372036854775807]
  # lockstep: give up on a cycle this long (wall time) after its first input arrived, and publish it marked
  # TIP_IMU_STALE / TIP_ENCODER_STALE (docs/services.md, "the input rule"), s (ours) [1.0e-4, 10.0]
  input_timeout_s: 0.05
  # a start inside a running system (a restarted estimator, docs/services.md): when the first cable lengths
  # put the tip farther than this from the rest tip, the EKF starts at the cable lengths' tip with a wide
  # prior, applies its corrections ungated and publishes tip_state without TIP_VALID until it has settled
  # (settle_*), m (ours) [1.0e-4, 1.0]
  join_offset_m: 0.005
  # prior sigma of the cable lengths' tip (the model's error), m (ours) [1.0e-4, 1.0]
  join_position_sigma_m: 0.02
  join_velocity_sigma_mps: 0.5  # prior sigma of the velocity (starts at 0), m/s (ours) [0.001, 10.0]
  # corrections applied ungated after a join; window + settle_nis_count must stay well below the bridge's
  # failsafe hold (0.5 s = 500 cycles), or the supervisor faults meanwhile (ours) [1, 100000]
  settle_window_corrections: 100
  # then consecutive NIS <= estimator.gate_chi2 before TIP_VALID (the gate is back from then on) (ours) [1,
  # 100000]
  settle_nis_count: 20
  # velocity from the cable lengths' change over this many cycles, at most the window (ours) [2, 100]
  join_velocity_cycles: 20
  # after settling, a gated NIS above this starts over as at a join (ours) [1.0, 1.0e+12]
  rejoin_nis: 1000.0

# ---- from controller_service.yaml ----
# cdcr-controller (controller/service/): its own section. Every value is the code default; unknown
# keys are an error. The service also reads `controllers:` (gains, same format as controllers.yaml,
# passed to Controller::configure) and `model:` (model.yaml) from the same file when present.
controller_service:
  # lockstep: give up on a cycle this long (wall time) after its first input arrived, and publish
  # UPDATE_INVALID_INPUT with the last tensions (docs/services.md, "the input rule"), s [1.0e-4, 10.0]
  input_timeout_s: 0.05
  status_period_s: 0.05     # cdcr/controller_status period, wall time, s [0.001, 10.0]
  # nominal control period: the dt of the first update after an activation, and of any cycle whose motor_state
  # t_s step is outside (0, 0.1] s (counted), s [1.0e-5, 0.1]
  period_s: 0.001
  # wall clock only (0 in lockstep): an input of the cycle that did not come is stood in for by the newest one
  # received if at most this many cycles old (counted: stale_inputs_total), cycles [0, 20]
  stale_input_max_cycles: 2

# ---- from supervisor.yaml ----
# cdcr-supervisor serve (supervisor/service/supervisor_core.hpp), at the code defaults. The supervisor
# also reads the `model:` section (deploy/config/model.yaml) for the approach and the workspace check.
supervisor:
  approach_ramp_s: 4.0          # run: minimum-jerk blend in configuration space to the trajectory's start ...
  approach_hold_s: 2.0          # ... then hold it (as the offline study's warm-up, deploy/config/study.yaml)
  trajectory_duration_s: 5.0    # circle/spiral duration when `run --duration-s` is not given (the paper's 5 s)
  trajectory_dir: ../trajectories  # `run NAME.csv` reads NAME.csv from this folder, never another path
                                #   (relative to this file; "": circle and spiral only)
  switch_lead_cycles: 50        # `switch NAME` without --at-s takes effect this many cycles ahead
  switch_min_lead_cycles: 2     # `switch --at-s T` refused when T is closer than this
  switch_reply_timeout_s: 2.0   # RESULT_FAILED when the bridge has not applied the new controller this long
                                # (plant time) after the effective cycle
  status_period_s: 0.1          # cdcr/system_status period (wall clock)
  default_active: ""            # controller name; "": the first controller seen becomes active ...
  default_standby: ""           # ... and the second standby
  controller_alive_s: 1.0       # `switch` only to a controller whose status is younger than this
  reachability_step_s: 0.001    # `run` checks every trajectory point at this time step
  health:
    lost_after_s: 1.0           # nothing received this long (or liveliness lost): LOST
    deadline_window_s: 1.0      # a deadline miss (or a skipped cable_cmd cycle) within this: DEGRADED
  fault:
    after_lost_s: 5.0           # motor bridge or estimator LOST this long while a trajectory runs: FAULT
                                # (long enough for a lockstep member timeout (2 s) and an estimator restart)
    failsafe_s: 0.5             # the bridge in failsafe this long (plant time) after applying: FAULT;
                                #   also in an e-stop this supervisor did not order (a forged decision)
    starved_fraction: 0.05      # more than this fraction of a window's cycles without the applied
                                # controller's command at the bridge in time (MotorState.commands_missing_total)
                                # while running: FAULT (the loop is starved); 0: off
    starved_window_s: 1.0       # s plant time: that window
    tracking_error_m: 0.08      # the estimator's tip farther than this from the reference ...
    tracking_error_s: 1.0       # ... for this long (plant time) while a trajectory runs: FAULT; 0 m: off
  workspace:
    min_arc_length_m: 0.15      # a reachable tip has a nominal arc length (model: rest_length_m 0.30) ...
    max_arc_length_m: 0.305     # ... within these bounds: the cables only shorten the backbone
