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
