#pragma once
/// @file
/// The simulated rig: a physical robot, NOT the controller's model. One rigid body per joint disk, a
/// discrete elastic rod (bending in two axes, torsion, shear, axial compression) between consecutive
/// disks and from the fixed base plate to disk 1, support springs between disks, four cables at 90
/// degrees routed through every disk and terminated at the last one (tension only), motors like the
/// QDD NU80-6 with spools, and, under water, buoyancy, Morison drag, added mass and a time-varying
/// current. A tip IMU like the MTi-630 and 16-bit encoders are its sensors. SI units; frames as in
/// model/types.hpp. Parameters: PlantParams, read from the `plant:` section of a configuration file.

#include <cstdint>
#include <random>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "model/types.hpp"

namespace cdcr::plant {

struct PlantParams;  // plant/plant_params.hpp
struct SpringParams;
struct WaterParams;

/// Beam rates of one support spring clamped to both disks, a closely coiled steel helix of length L
/// (the gap) between its two attachment points, in the proximal disk's frame. Rigidities of the helix
/// as an equivalent beam (Haringx, "On highly compressible helical springs and rubber rods", Philips
/// Res. Rep. 3, 1948/49; Timoshenko & Gere, "Theory of Elastic Stability", 2nd ed. 1961, sec. 2.19,
/// the same as Wahl's "Mechanical Springs", 2nd ed. 1963, ch. on lateral loading), at zero axial load:
///   bending  alpha0 = 2 E G I L / (pi n R (E + 2 G))   [N m^2]  (a moment alternately bends and twists the wire)
///   shear    beta0  = E I L / (pi n R^3)               [N]      (a shear force bends the coils in their plane)
/// with I = pi d^4 / 64 the wire's, R = D / 2. Both ends clamped to the disks (no end rotation
/// relative to its disk) make it a two-node Timoshenko beam: the lateral displacement v and rotation
/// theta of the distal end relative to the proximal one store
///   U = alpha0 / (2 L^3 (1 + Phi)) [12 v^2 - 12 L v theta + (4 + Phi) L^2 theta^2],  Phi = 12 alpha0 / (beta0 L^2),
/// whose v-v entry is Wahl's fixed-fixed (guided) lateral rate 1 / (L^3 / (12 alpha0) + L / beta0).
/// A twist phi about the spring's own axis bends the wire along its whole length 2 pi R n:
/// k = E I / (2 pi R n) = E d^4 / (64 D n), the torsion-spring rate. The axial rate G d^4 / (8 D^3 n) and
/// the axial load's P-delta stay with the point-to-point spring. The helix's own axial-load softening of
/// the lateral rate (Haringx) is left out: it is a few percent at the ~10 N per spring of the poses.
struct ClampedSpringRates {
  double k_vv = 0.0;      ///< N/m, lateral force per lateral offset
  double k_vt = 0.0;      ///< N/rad, lateral force per end rotation (and moment per offset, N m/m)
  double k_tt = 0.0;      ///< N m/rad, moment per end rotation about a lateral axis
  double k_twist = 0.0;   ///< N m/rad, about the spring's own axis
};

/// The rates above for the helix of `springs` spanning a gap of length_m.
ClampedSpringRates clamped_spring_rates(const SpringParams& springs, double length_m);

/// Linear water drag coefficients from the oscillatory Stokes boundary layer (Stokes' second problem,
/// e.g. Landau & Lifshitz, Fluid Mechanics, sec. 24; Batchelor, An Introduction to Fluid Dynamics,
/// sec. 5.13): a wall sliding at U cos(omega t) under fluid at rest feels the shear rho sqrt(nu omega) U
/// at 45 degrees of phase; the part in phase with the velocity, rho sqrt(nu omega / 2) = c_A per unit
/// area, dissipates (the rest is a small added mass, left out). It holds while the layer
/// sqrt(2 nu / omega) (0.7 mm at 4 rad/s) is thin against the body, at any amplitude; the quadratic
/// (form) drag of the Morison term adds to it at large amplitudes.
struct LinearDrag {
  double c_A = 0.0;           ///< N s/m^3, rho sqrt(nu omega / 2)
  double disk_lateral = 0.0;  ///< N s/m: edgewise, both faces slide at the full speed: 2 pi R^2 c_A
  double disk_axial = 0.0;    ///< N s/m: broadside, the faces do not slide; Stokes' 16 mu R (Lamb,
                              ///< Hydrodynamics, sec. 339) as the floor, the pressure drag stays quadratic
  double rod_per_m = 0.0;     ///< N s/m^2: a cylinder's potential-flow slip 2 U sin(theta) gives
                              ///< c_A int (2 sin)^2 a dtheta = 4 pi a c_A = 2 pi D c_A per metre
  double disk_spin = 0.0;     ///< N m s/rad: faces 2 int c_A (w r) r 2 pi r dr = pi R^4 c_A w, rim 2 pi R^3 t c_A
  double disk_rock = 0.0;     ///< N m s/rad: rim only (the faces move normal to themselves): pi R^3 t c_A
};

/// The coefficients above for one disk (radius, thickness) and the rod (diameter) in `water`.
LinearDrag linear_drag_coefficients(const WaterParams& water, double disk_radius_m, double disk_thickness_m,
                                    double rod_diameter_m);

/// Counters of what the plant clamped or flagged; never silently.
struct PlantCounters {
  std::uint64_t torque_commands_clamped = 0;   ///< commands beyond the motor's torque limit
  std::uint64_t non_finite_commands = 0;       ///< NaN/Inf commands (replaced by zero torque)
  std::uint64_t slack_cable_steps = 0;         ///< substeps with at least one slack cable
};

class Plant {
 public:
  /// Not real-time safe: validates params (throws std::invalid_argument) and allocates everything.
  Plant(const PlantParams& params, std::uint64_t seed);
  ~Plant();
  Plant(const Plant&);             ///< the plant is a value: copy = snapshot of the full state
  Plant& operator=(const Plant&);

  /// Straight backbone at rest, cables just taut, motors at zero torque, encoders zeroed, t = 0.
  void reset();

  /// Output-shaft torque command for each motor (positive winds the cable in). Values beyond the torque
  /// limit are clamped and counted; non-finite values become zero and are counted.
  void set_torque_command(const Vec4& torque_Nm) noexcept;

  /// Advances by dt_s with fixed internal substeps of params.substep_s (dt_s is split evenly).
  void step(double dt_s) noexcept;

  double time_s() const noexcept;
  TipState tip_truth() const noexcept;
  Vec4 cable_tension_N() const noexcept;        ///< true tension in each cable (>= 0)
  Vec4 cable_path_length_m() const noexcept;    ///< true cable path length base -> last disk
  MotorReading read_motors() noexcept;          ///< quantized encoders, measured speed and torque
  ImuSample read_imu() noexcept;                ///< noise, bias; counter increments per call
  Vec3 water_velocity_W_mps() const noexcept;   ///< current at the tip's position, zero in air
  /// True when the state is no robot's any more: the tip non-finite or farther than twice the
  /// backbone's length from the base (poses the plant has no contact model for, e.g. a knot through
  /// the base plate, or an unstable integration). Nothing after that is physics. Real-time safe.
  bool diverged() const noexcept;

  /// Constant external force on the last disk's centre (world frame), added every substep until
  /// changed; zero after reset(). For tests (static tip loads) and disturbance studies.
  void set_external_tip_force_W(const Vec3& force_N) noexcept;

  /// The IMU's constant biases drawn at reset (truth, for tests of the sensor model).
  Vec3 imu_accel_bias_B_mps2() const noexcept;
  Vec3 imu_gyro_bias_B_radps() const noexcept;

  /// Total mechanical energy (kinetic of disks and motors, elastic of rod, springs and cables,
  /// gravity). For tests: with damping, friction and water off it must stay constant.
  double mechanical_energy_J() const noexcept;

  /// Position of every disk's centre (index 0 = disk 1), for plots and tests.
  std::vector<Vec3> disk_positions_W_m() const;

  /// Orientation of every disk (index 0 = disk 1), for tests and the modes' shapes.
  std::vector<Quat> disk_orientations_WB() const;

  /// @name Linearisation interface (plant/modes.hpp); not real-time safe.
  /// Generalised coordinates: per disk its world position (3) and a body-frame rotation increment (3),
  /// then the four motor angles: 6 count + 4. Their velocities: world velocity, body rate, motor speed.
  ///@{
  int generalized_dof() const noexcept;
  /// True (unquantised) output-shaft angles, the last four coordinates.
  Vec4 motor_angles_rad() const noexcept;
  /// Moves the coordinates by dq (rotations right-multiplied: q_WB <- q_WB exp(dphi)); velocities unchanged.
  void displace(const Eigen::VectorXd& dq);
  Eigen::VectorXd generalized_velocities() const;
  void set_generalized_velocities(const Eigen::VectorXd& v);
  /// The generalised accelerations of the current state (time frozen, the motors applying the commanded
  /// torque: current loop settled, torque-speed line left out): the continuous-time dynamics that
  /// step() integrates, without integrating them.
  Eigen::VectorXd generalized_accelerations() const;
  ///@}

  const PlantParams& params() const noexcept;
  const PlantCounters& counters() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdcr::plant
