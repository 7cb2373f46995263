#pragma once
/// @file
/// Parameters of the simulated rig (the `plant:` section of a YAML file). Every default is the rig
/// preset, mirrored one to one by deploy/config/plant_rig.yaml (a test keeps the two equal).

#include <numbers>

#include "model/types.hpp"

namespace YAML { class Node; }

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
};

/// The joint disks (solid PLA cylinders), equally spaced along the rod; the last one is the tip.
struct DiskParams {
  int count = 6;                          ///< disk k (1..count) sits at s = k * length / count
  double diameter_m = 0.06;
  double thickness_m = 0.004;
  double density_kg_per_m3 = 1240.0;      ///< PLA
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
};

/// The current (the paper's disturbance T_d): u(t) = mean + amplitude .* sin(2 pi t / period) + OU noise.
struct CurrentParams {
  Vec3 mean_mps{0.03, 0.01, 0.0};
  Vec3 amplitude_mps{0.02, 0.02, 0.0};
  double period_s = 4.0;
  double noise_sigma_mps = 0.01;          ///< stationary standard deviation of the Ornstein-Uhlenbeck part
  double noise_time_constant_s = 0.5;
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
};

/// Tip IMU like the Xsens MTi-630. Noise sigma per sample = density / sqrt(time since last read).
struct ImuParams {
  double accel_noise_density_mps2_per_rtHz = 6.0e-4;
  double accel_bias_sigma_mps2 = 0.02;        ///< constant per axis, drawn at reset
  double gyro_noise_density_radps_per_rtHz = 1.2e-4;
  double gyro_bias_sigma_radps = 1.0e-3;
  double orientation_noise_rad = 0.005;       ///< per axis, small rotation applied to the true q_WB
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
  /// From the `plant:` section: missing keys keep the defaults, unknown keys throw
  /// std::invalid_argument naming the key. The result is validated.
  static PlantParams from_yaml(const YAML::Node& plant_section);
};

}  // namespace cdcr::plant
