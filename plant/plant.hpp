#pragma once
/// @file
/// The simulated rig: a physical robot, NOT the controller's model. One rigid body per joint disk, a
/// discrete elastic rod (bending in two axes, torsion, shear, axial compression) between consecutive
/// disks and from the fixed base plate to disk 1, support springs between disks, four cables at 90
/// degrees routed through every disk and terminated at the last one (tension only), motors like the
/// QDD NU80-6 with spools, and, under water, buoyancy, Morison drag, added mass and a time-varying
/// current. A tip IMU like the MTi-630 and 16-bit encoders are its sensors. SI units; frames as in
/// model/types.hpp. Parameters: PlantParams, loaded from the `plant:` section of a YAML file.

#include <cstdint>
#include <random>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "model/types.hpp"

namespace YAML { class Node; }

namespace cdcr::plant {

struct PlantParams;  // plant/plant_params.hpp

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
