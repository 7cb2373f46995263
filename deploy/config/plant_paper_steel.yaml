# The paper's simulated robot (Chen, Ming, Qin, Robotica 2024, section 4) as a physical plant:
#   cdcr-sim --config deploy/config/plant_paper_steel.yaml --scenario paper
# "paper" marks the paper's values; "ours" marks what the paper leaves open, and why we chose it.
# Keys not listed keep the rig's defaults (deploy/config/plant_rig.yaml, deploy/config/model.yaml).
# docs/paper_setting.md reports what this robot does on the paper's trajectories: a steel backbone
# cannot shorten, and both trajectories need it shortened (circle L = 27.7 cm, spiral ~24 cm of 30).
plant:
  # Semi-implicit Euler: the steel rod's stiff segment coordinates (E A / h = 1.3e7 N/m axially,
  # kappa G A / h = 4.5e6 N/m in shear, per 5 cm segment on ~15 g per disk) put the fastest modes at
  # ~6e4 rad/s, and the Kelvin-Voigt damping c = 2 zeta sqrt(k m) at a rate c / m of the same order.
  # Measured (the plant alone for 1 s at rest, one cable at 0.5 N m, four at 3 and at 6 N m;
  # tools/sim/test/steel_preset_test.cpp): zeta 0.3 holds at 1e-5 s and diverges at 3e-5 s; the rig's
  # zeta 1.0 diverges even at 5e-6 s. So zeta 0.3 at 1e-5 s.
  substep_s: 1.0e-5
  rod:
    length_m: 0.30               # paper: "the flexible support length l is 30 cm"
    # ours: the paper gives no diameter for its simulated backbone (its rig's rubber rod is 1 cm; a 1 cm
    # steel rod has E I = 103 N m^2: the 400 N cable limit would bend it 0.03 rad). With 2 mm
    # (E I = 0.165 N m^2, E A = 6.6e5 N) the rod carries most of the bending stiffness (below) and the
    # circle's 127 deg bend takes 1.5 N m, 58 N on one cable; measured (steel_preset_test): four cables at
    # 200 N keep it straight, at the full 400 N it buckles sideways (the tip at (21.1, -0.1, 13.8) cm).
    diameter_m: 0.002
    youngs_modulus_Pa: 2.1e11    # paper: E = 210 GPa
    shear_modulus_Pa: 8.0e10     # paper: G = 80 GPa
    density_kg_per_m3: 8000.0    # paper: rho = 8000 kg/m^3
    # ours: the rig's 1.0 is unstable here (above). Steel's own loss factor is ~1e-3; 0.3 per segment
    # stands for the assembly (disk joints, springs, cables through the holes) and is stable at 1e-5 s.
    damping_ratio: 0.3
  disks:
    diameter_m: 0.06             # paper: "the diameter of the bone disk is set to 6 cm"
    # ours: PLA as on the rig, 4 mm thick. The paper's material values may be meant for the disks as
    # well; it does not say, and steel disks (90 g each) would weigh more than the rod can hold straight.

# The controllers' nominal model of THIS robot, derived like deploy/config/model.yaml (six 5 cm gaps in
# series; per gap the rod's stiffness plus the rig's four 600 N/m springs at 24 mm):
model:
  # per gap: E I / h = 0.165 / 0.05 = 3.299 N m/rad, springs 4 x 600 x 0.024^2 / 2 = 0.691 N m/rad;
  # (3.299 + 0.691) / 6 = 0.665 N m/rad (the rig's: 0.120)
  bending_stiffness_Nm_per_rad: 0.665
  # per gap: E A / h = 6.597e5 / 0.05 = 1.319e7 N/m, springs 4 x 600 = 2400 N/m; (1.319e7 + 2400) / 6
  # = 2.20e6 N/m (the rig's: 1185). The backbone is in effect inextensible.
  axial_stiffness_N_per_m: 2.1995e6
  # six 14.0 g PLA disks (pi 0.03^2 x 0.004 x 1240) + the 7.5 g steel rod (8000 x pi 0.001^2 x 0.3)
  moving_mass_kg: 0.0917
  net_weight_N: 0.900            # 0.0917 kg x 9.81 m/s^2, in air
