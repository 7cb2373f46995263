# The controller's nominal model (model/nominal_model.hpp): ONE constant-curvature segment with axial
# compression, q = (theta_x, theta_y, L). Values are the code defaults, derived from the rig's design,
# not fitted to the plant: the plant's extra detail is part of the lumped uncertainty the paper's
# controllers must handle. SI units.
model:
  rest_length_m: 0.30                 # L0, unloaded backbone length
  cable_radius_m: 0.025               # cable holes' distance from the axis
  cable_angle_rad: [0.0, 1.5707963267948966, 3.141592653589793, 4.71238898038469]  # cable i at i*90 deg from +x
  bending_stiffness_Nm_per_rad: 0.120 # six gaps in series of (rubber E I / 0.05 m + four 600 N/m springs at 24 mm)
  axial_stiffness_N_per_m: 1185.0     # six gaps in series of (rubber E A / 0.05 m + 4 x 600 N/m)
  bending_damping_Nms_per_rad: 0.01
  axial_damping_Ns_per_m: 2.0
  moving_mass_kg: 0.11                # six 14 g PLA disks + the 26 g rubber rod
  mass_points: 6                      # lumped at the disks' arc fractions k/6
  net_weight_N: 1.08                  # weight in air; buoyancy under water is left to the uncertainty F
  motor_inertia_kg_m2: 1.0e-3         # motor output side: it moves with the cables (J/r^2 = 4.4 kg per cable)
  motor_viscous_friction_Nms_per_rad: 0.02
