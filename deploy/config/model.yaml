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
