#pragma once
/// @file
/// Parameters of the simulated rig (the `plant:` section of a configuration file). Every default is the rig
/// preset, mirrored one to one by deploy/config/plant_rig.yaml (a test keeps the two equal).

#include <numbers>

#include "model/types.hpp"

namespace cdcr::plant {

/// The elastic backbone (a rubber rod), discretised into one elastic segment per disk gap.
struct RodParams {
  double length_m = 0.30;                 ///< total length base plate -> last disk
  double diameter_m = 0.010;
  double youngs_modulus_Pa = 3.0e6;       ///< E (rubber)
  double shear_modulus_Pa = 1.0e6;        ///< G
  double density_kg_per_m3 = 1100.0;      ///< mass (and volume, in water) lumped onto the disks
  double shear_coefficient = 0.9;         ///< Timoshenko kappa for a solid circular section
  /// Kelvin-Voigt damping of every relative coordinate (3 rotations, 3 translations) of a segment,
  /// as a damping ratio: c_i = 2 zeta sqrt(k_i m_i) with k_i the segment's stiffness on that
  /// coordinate and m_i the mass (translations) or principal inertia (rotations) of one disk.
  /// 1.0 per segment gives the first global bending mode a few percent of critical damping, about
  /// what a rubber rod's loss factor gives; 0.05 left the tip swinging for seconds after every move.
  double damping_ratio = 1.0;

  /// Its keys (config/archive.hpp): config::read_params<RodParams>(section) reads them, print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("length_m", length_m, "m, total length, base plate -> last disk (rig)");
    a.visit("diameter_m", diameter_m, "m (rig)");
    a.visit("youngs_modulus_Pa", youngs_modulus_Pa, "Pa, E of rubber");
    a.visit("shear_modulus_Pa", shear_modulus_Pa, "Pa, G of rubber");
    a.visit("density_kg_per_m3", density_kg_per_m3, "kg/m^3, lumped onto the disks (mass and, in water, volume)");
    a.visit("shear_coefficient", shear_coefficient, "Timoshenko kappa, solid circular section");
    a.visit("damping_ratio", damping_ratio,
            "Kelvin-Voigt, per relative coordinate, referred to one disk (ours: rubber is lossy)");
  }
};

/// The joint disks (solid PLA cylinders), equally spaced along the rod; the last one is the tip.
struct DiskParams {
  int count = 6;                          ///< disk k (1..count) sits at s = k * length / count
  double diameter_m = 0.06;
  double thickness_m = 0.004;
  double density_kg_per_m3 = 1240.0;      ///< PLA

  /// Its keys (config/archive.hpp): config::read_params<DiskParams>(section) reads them, print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("count", count, "disk k at s = k * length / count; the last one is the tip");
    a.visit("diameter_m", diameter_m, "m");
    a.visit("thickness_m", thickness_m, "m");
    a.visit("density_kg_per_m3", density_kg_per_m3, "kg/m^3, PLA");
  }
};

/// Linear point-to-point support springs between consecutive disks (and base plate -> disk 1).
/// The paper's rig has 20 springs; we use `per_gap` in EVERY gap because without support in the
/// base gap the rubber rod buckles under the disks' weight. They sit at 24 mm from the axis (between
/// the cables at 25 mm): at 18 mm the backbone buckled sideways under the 70-84 N of cable tension
/// that the spiral's poses (6-7 cm of compression) need, since a spring's bending stiffness grows with the
/// square of its radius while its axial stiffness, which sets that tension, does not.
struct SpringParams {
  bool enabled = true;
  int per_gap = 4;
  double radius_m = 0.024;                ///< attachment radius on both disks (see SpringParams)
  double first_angle_rad = std::numbers::pi / 4;  ///< spring j at first_angle + j 2 pi / per_gap (between the cables)
  double stiffness_N_per_m = 600.0;       ///< rest length = gap length
  double damping_Ns_per_m = 0.5;
  double solid_length_fraction = 0.3;     ///< coils touch below this fraction of the gap
  /// A solid spring (per spring): holds full pull (4 x 400 N) within ~4 mm. Stiffer is not stable in
  /// air at substep_s: with the springs at 24 mm, 4e5 put the solid chain's fastest tilting mode past
  /// the semi-implicit Euler limit (omega dt = 2) and a full pull blew the state up to NaN in 5 ms.
  double contact_stiffness_N_per_m = 1.0e5;
  /// Springs clamped to both disks (true): each spring is also an elastic beam between its two
  /// attachment points, with the shear (lateral), bending and own-axis torsion stiffness of the steel
  /// helix described below (plant.cpp, clamped_spring_stiffness). Without it (false, the plant before
  /// issue 13) a spring is a point-to-point axial spring only and adds no shear or torsional stiffness.
  bool clamped = true;
  /// The helix of one spring, chosen so its axial rate G d^4 / (8 D^3 n) is stiffness_N_per_m
  /// (validate() requires agreement within 1 %): 0.9 mm music wire, 10 mm mean coil diameter,
  /// 10.8 active coils -> 599.9 N/m. Used only for the clamped spring's lateral, bending and torsion rates.
  double wire_diameter_m = 0.9e-3;
  double mean_coil_diameter_m = 0.010;
  double active_coils = 10.8;
  double wire_youngs_modulus_Pa = 206.0e9;  ///< spring steel (music wire, ASTM A228)
  double wire_shear_modulus_Pa = 79.0e9;    ///< spring steel (music wire, ASTM A228)

  /// Its keys (config/archive.hpp): config::read_params<SpringParams>(section) reads them, print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("enabled", enabled, "support springs on (false: none)");
    a.visit("per_gap", per_gap, "in every gap, base -> disk 1 included (ours; the paper has 20 in all)");
    a.visit("radius_m", radius_m, "m, attachment radius (ours: 18 mm buckled under the spiral's compression)");
    a.visit("first_angle_rad", first_angle_rad,
            "rad (45 deg), spring j at first + j 2 pi / per_gap: between the cables");
    a.visit("stiffness_N_per_m", stiffness_N_per_m, "N/m, rest length = gap length");
    a.visit("damping_Ns_per_m", damping_Ns_per_m, "N s/m");
    a.visit("solid_length_fraction", solid_length_fraction,
            "coils touch below this fraction of the gap (disk contact)");
    a.visit("contact_stiffness_N_per_m", contact_stiffness_N_per_m,
            "N/m per solid spring: full pull within ~4 mm (ours: 4e5 is unstable in air)");
    a.visit("clamped", clamped, "clamped to both disks: shear, bending, torsion of the helix (false: axial only)");
    a.visit("wire_diameter_m", wire_diameter_m, "m, d: music wire; G d^4 / (8 D^3 n) within 1 % of stiffness_N_per_m");
    a.visit("mean_coil_diameter_m", mean_coil_diameter_m, "m, D (outer 10.9 mm)");
    a.visit("active_coils", active_coils, "n");
    a.visit("wire_youngs_modulus_Pa", wire_youngs_modulus_Pa, "Pa, E of spring steel (ASTM A228)");
    a.visit("wire_shear_modulus_Pa", wire_shear_modulus_Pa, "Pa, G of spring steel (ASTM A228)");
  }
};

/// Four cables at hole_radius, cable i at i * 90 deg from +x, routed frictionlessly through every
/// disk and terminated at the last disk. Tension T = max(0, EA/l_free (l - l_free) + c d(l - l_free)/dt).
struct CableParams {
  double hole_radius_m = 0.025;
  double axial_stiffness_N = 3.0e4;       ///< EA, effective (a 1 mm UHMWPE cable is ~8e4 N; terminations soften it)
  double damping_Ns_per_m = 20.0;         ///< well below the explicit-integration limit for a 14 g disk
  /// Free length at reset minus the straight path length (0 = just taut; > 0 slack; < 0 pretension).
  /// For tests and studies of slack or pretensioned cables.
  double rest_length_offset_m = 0.0;
  /// Friction of each cable in the disks' holes (and the base plate's): capstan law per hole,
  /// T_out = T_in exp(mu theta tanh(v / friction_smoothing_speed_mps)), theta the cable's wrap angle
  /// there and v its sliding speed through the hole. false: frictionless, the default: mu is assumed,
  /// not measured, and neither the collocated feedback nor the allocation compensates it yet, so with
  /// it on the spiral tracks 3-4 times worse (docs/study.md, "plant variations"); it is a variation to
  /// study, not the rig we know.
  bool friction_enabled = false;
  /// UHMWPE braid on PLA: an assumed value, the middle of the 0.1-0.2 usually quoted for UHMWPE sliding
  /// on polymers, not a measurement of this rig. The per-hole (discrete) capstan model is the one of
  /// e.g. Wang, Du & Mao, "Cosserat rod-based tendon friction modeling ... for tendon-driven continuum
  /// robots", Micromachines 16(3):346, 2025 (friction between the tendons and the disks' guide holes).
  double friction_coefficient = 0.15;
  /// Sliding speed over which the friction's sign is smoothed (tanh). The smoothed law acts as a viscous
  /// damper of slope mu theta T / v_s below it; 5 mm/s keeps that slope under the explicit-integration
  /// limit at the 0.1 ms substep for the tensions the workspace needs (PlantRobustness tests).
  double friction_smoothing_speed_mps = 0.005;

  /// Its keys (config/archive.hpp): config::read_params<CableParams>(section) reads them, print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("hole_radius_m", hole_radius_m, "m, cable i at i * 90 deg from +x");
    a.visit("axial_stiffness_N", axial_stiffness_N, "N, effective EA including terminations (1 mm UHMWPE ~8e4 N)");
    a.visit("damping_Ns_per_m", damping_Ns_per_m, "N s/m on the stretch rate (explicit-integration limit ~280)");
    a.visit("rest_length_offset_m", rest_length_offset_m,
            "m, free length at reset minus straight path (0 = just taut)");
    a.visit("friction_enabled", friction_enabled, "capstan friction in every hole (off: mu is assumed, not measured)");
    a.visit("friction_coefficient", friction_coefficient, "mu, UHMWPE on PLA (assumed: middle of the usual 0.1-0.2)");
    a.visit("friction_smoothing_speed_mps", friction_smoothing_speed_mps,
            "m/s, v_s of tanh(v / v_s): below it the friction is viscous");
  }
};

/// Where the encoder sits: on the output shaft (2^bits counts per output revolution) or on the
/// motor shaft before the gear (2^bits * gear_ratio counts per output revolution).
enum class EncoderLocation { kOutput, kMotor };

/// Motors like the QDD NU80-6, modelled on the output side: J theta_ddot = tau - friction - r T.
struct MotorParams {
  double torque_limit_Nm = 6.0;           ///< output side; commands beyond it are clamped
  double gear_ratio = 6.0;                ///< encoder resolution (EncoderLocation::kMotor)
  double spool_radius_m = kSpoolRadius_m;
  /// Rotor inertia reflected through the gear (N^2 J_rotor) + spool. Not in the public datasheet: we assume
  /// 2.8e-5 kg m^2 for the rotor (x 36). It moves with the cables, so the nominal model includes it.
  double output_inertia_kg_m2 = 1.0e-3;
  /// Output speed at which the drive has no torque left (back-EMF at 42 V); the torque available in the
  /// direction of motion falls linearly to zero there. NU80-6: 250 rpm nominal, about 300 rpm no load.
  double no_load_speed_radps = 31.4;
  double torque_time_constant_s = 1.0e-3; ///< first-order current-loop response to the clamped command
  /// Residual after the drive's own friction compensation; smoothed with tanh(omega / friction_smoothing_radps).
  double coulomb_friction_Nm = 0.01;
  double friction_smoothing_radps = 0.01;
  double viscous_friction_Nms_per_rad = 0.02;
  int encoder_bits = 16;                  ///< absolute multi-turn, zero at reset
  EncoderLocation encoder_location = EncoderLocation::kOutput;
  double torque_noise_Nm = 0.005;         ///< white noise on the reported torque (current sensing)
  double speed_noise_radps = 0.005;       ///< white noise on the reported speed (drive's estimate)

  /// Its keys (config/archive.hpp): config::read_params<MotorParams>(section) reads them, print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("torque_limit_Nm", torque_limit_Nm, "N m, output side; commands beyond it are clamped (paper)");
    a.visit("no_load_speed_radps", no_load_speed_radps, "rad/s (300 rpm): no torque left in the direction of motion");
    a.visit("gear_ratio", gear_ratio, "6:1 reduction (encoder resolution if encoder_location = motor)");
    a.visit("spool_radius_m", spool_radius_m, "m, cable spool: a rig constant, set as rig.spool_radius_m");
    a.visit("output_inertia_kg_m2", output_inertia_kg_m2, "kg m^2, rotor (assumed 2.8e-5) x 36 + spool (ours)");
    a.visit("torque_time_constant_s", torque_time_constant_s, "s, first-order current-loop response");
    a.visit("coulomb_friction_Nm", coulomb_friction_Nm, "N m, residual after the drive's friction compensation");
    a.visit("friction_smoothing_radps", friction_smoothing_radps, "rad/s, Coulomb friction ~ tanh(omega / this)");
    a.visit("viscous_friction_Nms_per_rad", viscous_friction_Nms_per_rad, "N m s/rad");
    a.visit("encoder_bits", encoder_bits, "counts per revolution = 2^bits, absolute multi-turn, zero at reset");
    a.choice("encoder_location", encoder_location,
             {{"output", EncoderLocation::kOutput}, {"motor", EncoderLocation::kMotor}}, "encoder's shaft");
    a.visit("torque_noise_Nm", torque_noise_Nm, "N m, white noise on the reported torque");
    a.visit("speed_noise_radps", speed_noise_radps, "rad/s, white noise on the reported speed");
  }
};

/// The current (the paper's disturbance T_d): u(t) = mean + amplitude .* sin(2 pi t / period) + OU noise.
struct CurrentParams {
  Vec3 mean_mps{0.03, 0.01, 0.0};
  Vec3 amplitude_mps{0.02, 0.02, 0.0};
  double period_s = 4.0;
  double noise_sigma_mps = 0.01;          ///< stationary standard deviation of the Ornstein-Uhlenbeck part
  double noise_time_constant_s = 0.5;

  /// Its keys (config/archive.hpp): config::read_params<CurrentParams>(section) reads them, print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("mean_mps", mean_mps, "m/s");
    a.visit("amplitude_mps", amplitude_mps, "m/s, of sin(2 pi t / period)");
    a.visit("period_s", period_s, "s");
    a.visit("noise_sigma_mps", noise_sigma_mps, "m/s, stationary sigma of the Ornstein-Uhlenbeck part");
    a.visit("noise_time_constant_s", noise_time_constant_s, "s");
  }
};

/// Under water: buoyancy, Morison drag, added mass, Froude-Krylov force from the current's
/// acceleration, rotational drag. All of it is off in air (enabled = false).
struct WaterParams {
  bool enabled = false;
  double density_kg_per_m3 = 1000.0;
  double disk_axial_drag_coefficient = 1.2;    ///< on pi R^2, along the disk axis
  double disk_lateral_drag_coefficient = 1.0;  ///< on 2 R thickness, across the axis
  double rod_drag_coefficient = 1.2;           ///< on diameter x segment length, across the axis
  double lateral_added_mass_coefficient = 1.0; ///< times the displaced mass (disk + lumped rod)
  double axial_added_mass_coefficient = 1.0;   ///< times (8/3) rho R^3 (potential flow, thin disk)
  /// Times (16/45) rho R^5, the potential-flow added inertia of a thin disk rocking about a diameter.
  double rocking_added_inertia_coefficient = 1.0;
  /// Rocking drag: each face element sees normal speed omega y, giving a torque
  /// -(4/15) rho Cd R^5 omega |omega| about each lateral axis. Spin about the axis is undamped by water.
  double rocking_drag_coefficient = 1.2;
  /// Linear (viscous, laminar) drag beside the quadratic one: the oscillatory Stokes boundary layer's
  /// skin friction on the disks' faces and the rod, and on the disks' faces when they spin (plant.cpp,
  /// linear_drag_coefficients). The quadratic drag vanishes at millimetre amplitudes; this does not.
  /// false: quadratic drag only (the plant before issue 13).
  bool linear_drag_enabled = true;
  double kinematic_viscosity_m2_per_s = 1.0e-6;  ///< water at 20 C
  /// The Stokes layer's thickness sqrt(2 nu / omega) depends on the motion's frequency; the linear drag
  /// is evaluated at this one: the first bending mode under water (~4 rad/s, cdcr-plant-modes).
  double linear_drag_reference_frequency_radps = 4.0;
  CurrentParams current;

  /// Its keys (config/archive.hpp): config::read_params<WaterParams>(section) reads them, print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("enabled", enabled, "in air (false) all water effects are off");
    a.visit("density_kg_per_m3", density_kg_per_m3, "kg/m^3");
    a.visit("disk_axial_drag_coefficient", disk_axial_drag_coefficient,
            "Cd on pi R^2 along the disk axis (flat plate)");
    a.visit("disk_lateral_drag_coefficient", disk_lateral_drag_coefficient, "Cd on 2 R thickness across the axis");
    a.visit("rod_drag_coefficient", rod_drag_coefficient, "Cd on diameter x segment length (cylinder in cross flow)");
    a.visit("lateral_added_mass_coefficient", lateral_added_mass_coefficient,
            "Ca times the displaced mass (disk + lumped rod)");
    a.visit("axial_added_mass_coefficient", axial_added_mass_coefficient,
            "times (8/3) rho R^3 (potential flow, thin disk)");
    a.visit("rocking_added_inertia_coefficient", rocking_added_inertia_coefficient,
            "times (16/45) rho R^5 (potential flow, thin disk)");
    a.visit("rocking_drag_coefficient", rocking_drag_coefficient, "Cd of the face pressure when the disk rocks");
    a.visit("linear_drag_enabled", linear_drag_enabled,
            "laminar skin friction (Stokes layer) beside the quadratic drag (false: quadratic only)");
    a.visit("kinematic_viscosity_m2_per_s", kinematic_viscosity_m2_per_s, "m^2/s, water at 20 C");
    a.visit("linear_drag_reference_frequency_radps", linear_drag_reference_frequency_radps,
            "rad/s, the Stokes layer's frequency: the first bending mode under water");
    a.section("current", current, "the paper's disturbance T_d: mean + amplitude sin + Ornstein-Uhlenbeck noise");
  }
};

/// Tip IMU like the Xsens MTi-630. Noise sigma per sample = density / sqrt(time since last read).
struct ImuParams {
  double accel_noise_density_mps2_per_rtHz = 6.0e-4;
  double accel_bias_sigma_mps2 = 0.02;        ///< constant per axis, drawn at reset
  double gyro_noise_density_radps_per_rtHz = 1.2e-4;
  double gyro_bias_sigma_radps = 1.0e-3;
  double orientation_noise_rad = 0.005;       ///< per axis, small rotation applied to the true q_WB

  /// Its keys (config/archive.hpp): config::read_params<ImuParams>(section) reads them, print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("accel_noise_density_mps2_per_rtHz", accel_noise_density_mps2_per_rtHz, "m/s^2/sqrt(Hz)");
    a.visit("accel_bias_sigma_mps2", accel_bias_sigma_mps2, "m/s^2, constant per axis drawn at reset");
    a.visit("gyro_noise_density_radps_per_rtHz", gyro_noise_density_radps_per_rtHz, "rad/s/sqrt(Hz)");
    a.visit("gyro_bias_sigma_radps", gyro_bias_sigma_radps, "rad/s, constant per axis drawn at reset");
    a.visit("orientation_noise_rad", orientation_noise_rad, "rad per axis, on the reported orientation");
  }
};

struct PlantParams {
  double substep_s = 1.0e-4;              ///< fixed integration substep (semi-implicit Euler)
  double gravity_mps2 = 9.81;             ///< along -z of W; 0 turns gravity off
  RodParams rod;
  DiskParams disks;
  SpringParams springs;
  CableParams cables;
  MotorParams motors;
  WaterParams water;
  ImuParams imu;

  /// Throws std::invalid_argument naming the key (e.g. "plant.disks.count"), the value and the limit.
  void validate() const;
  /// Its keys (config/archive.hpp): config::read_params<PlantParams>(file.section("plant")) reads them
  /// (missing keys keep the defaults, unknown keys throw naming the key; then validate()),
  /// print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("substep_s", substep_s, "s, fixed semi-implicit Euler substep (stable with margin at 1e-4)");
    a.visit("gravity_mps2", gravity_mps2, "m/s^2 along -z of W; 0 turns gravity off");
    a.section("rod", rod, "rubber backbone, one elastic segment per disk gap (the paper's rig)");
    a.section("disks", disks, "PLA joint disks, solid cylinders, equally spaced");
    a.section("springs", springs, "support springs; the paper has 20, we use per_gap in every gap (ours)");
    a.section("cables", cables, "four cables through every disk, terminated at the last one, tension only");
    a.section("motors", motors, "INNFOS QDD NU80-6, output-side model");
    a.section("water", water, "buoyancy, Morison drag, added mass, current");
    a.section("imu", imu, "Xsens MTi-630-like, at the tip disk centre; sigma = density / sqrt(read interval)");
  }
};

}  // namespace cdcr::plant
