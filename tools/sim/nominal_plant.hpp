#pragma once
/// @file
/// The controllers' own nominal model as the plant (`cdcr-sim --plant nominal`): the check the paper's
/// simulation is, controllers against the model they were designed on plus a lumped disturbance F
/// (eq. 4), instead of against a physical robot.
///
/// Dynamics, in the model's configuration q = (theta_x, theta_y, L) (model/nominal_model.hpp):
///   M(q) q_ddot + C(q, q_dot) q_dot + D q_dot + P(q) = -(dl/dq)^T (eta tau / r) + M(q) J(q)^-1 d(t)
/// M(q) and D include the motors (the model's motor inertia and viscous friction reflected through the
/// spools: the cables are inextensible here, so motor angle = (L0 - l_i) / r exactly), P(q) is the
/// model's potential_force, tau the output torques, eta the drive-train efficiency the study assumes
/// (tension = eta tau / r), J the tip Jacobian. C q_dot comes from the Lagrangian,
/// M_dot q_dot - 1/2 d/dq (q_dot^T M q_dot), by central differences of mass_matrix(): a formulation
/// independent of the controllers' closed-form task dynamics. Integrated by classical RK4 (torque held
/// over a step, as the zero-order hold of the loop), in substeps of at most max_substep_s.
///
/// The lumped disturbance d(t) is a task-space acceleration, bounded and time-varying per axis:
/// d_i(t) = mean_i + amplitude_i sin(frequency_i t + phase_i). The paper names the disturbance T_d of
/// eq. 2 (friction, unknown interference) and the lumped F of eq. 4, but prints neither its form nor its
/// size for section 4; the defaults are the lumped disturbance of design/controllers.md's prototype (a
/// 3-axis double integrator a_ddot = u + d in cm, controller/test/reading_test.cpp): (5 + 5 sin 2t,
/// -3 + 4 cos 1.5t, 4 sin t) cm/s^2. As a force it is F = I_hat(a) d (I_hat = J^-T M J^-1), so it
/// disturbs every direction by the same acceleration although the motors make I_hat ~50x heavier
/// along the backbone than across it.
///
/// Sensors: the true tip (the study adds its noise), the motors' encoders (angle (L0 - l_i) / r,
/// quantized like the physical plant's) and speeds (with the physical plant's noise). No IMU: estimate
/// feedback is refused by the study for this plant.

#include <cstdint>
#include <random>

#include "model/nominal_model.hpp"
#include "plant/plant_params.hpp"
#include "tools/sim/sim_plant.hpp"

namespace cdcr::study {

/// The `nominal_plant:` section of a study configuration.
struct NominalPlantParams {
  Vec3 disturbance_mean_mps2{0.05, -0.03, 0.0};        ///< d(t)'s constant part, task space
  Vec3 disturbance_amplitude_mps2{0.05, 0.04, 0.04};   ///< amplitude of each axis' sine
  Vec3 disturbance_frequency_radps{2.0, 1.5, 1.0};
  Vec3 disturbance_phase_rad{0.0, 1.5707963267948966, 0.0};  ///< pi/2 on y: the prototype's 4 cos 1.5t
  /// Where the controller under test takes over, from the trajectory's first point (replaces
  /// study.start_offset_m on this plant). The paper's runs converge (its peak errors, 0.2-1.8 cm, and
  /// "faster convergence"), so they start off the trajectory, though not at its stated [0, 0, l], 28 cm
  /// from the circle; 0.5 cm along +x is design/controllers.md's prototype start (and
  /// controller/test/reading_test.cpp's, closed_loop_test.cpp's): taken from there, not fitted to this
  /// plant's results (docs/paper_setting.md shows the other starts that were run).
  Vec3 start_offset_m{0.005, 0.0, 0.0};
  /// RK4 substep bound. 1 ms resolves the fastest mode (axial: ~8 rad/s on the rig's model, ~350 rad/s
  /// on the steel preset's, omega dt = 0.35 against RK4's limit 2.8) and the 1-2 rad/s disturbance.
  double max_substep_s = 1.0e-3;

  /// Throws std::invalid_argument naming the key, the value and the limit.
  void validate() const;
  /// Its keys (config/archive.hpp): config::read_params<NominalPlantParams>(section) reads them,
  /// print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("disturbance_mean_mps2", disturbance_mean_mps2, "d(t)'s constant part, task space, m/s^2 (ours)");
    a.visit("disturbance_amplitude_mps2", disturbance_amplitude_mps2, "amplitude of each axis' sine, m/s^2 (ours)");
    a.visit("disturbance_frequency_radps", disturbance_frequency_radps, "frequency of each axis' sine, rad/s (ours)");
    a.visit("disturbance_phase_rad", disturbance_phase_rad, "phase of each axis' sine, rad (ours)");
    a.visit("start_offset_m", start_offset_m,
            "the controller takes over this far from the trajectory's first point, m (ours)");
    a.visit("max_substep_s", max_substep_s, "RK4 substep bound, s, in [1e-6, 1e-3] (ours)");
  }
};

/// The nominal model integrated as a plant (see the file comment).
class NominalPlant final : public SimPlant {
 public:
  /// `motors`: the drives' torque limit, encoder resolution and speed noise (the physical plant's);
  /// `efficiency`: tension = efficiency * torque / spool radius. Throws std::invalid_argument for bad
  /// parameters. Starts at reset().
  NominalPlant(const model::NominalModel& model, const NominalPlantParams& params, const plant::MotorParams& motors,
               double efficiency, std::uint64_t seed);

  /// Straight, at rest, in static equilibrium under gravity with zero torque; t = 0.
  void reset();
  /// For tests: the state, at time t_s.
  void set_state(const Vec3& q, const Vec3& q_dot, double t_s = 0.0) noexcept;
  /// For tests: the lumped disturbance on or off (on by default).
  void enable_disturbance(bool on) noexcept { disturbance_on_ = on; }

  std::unique_ptr<SimPlant> clone() const override { return std::make_unique<NominalPlant>(*this); }
  /// Clamped to [0, torque limit] (counted): a drive cannot push through a cable.
  void set_torque_command(const Vec4& torque_Nm) noexcept override;
  void step(double dt_s) noexcept override;
  TipState tip_truth() const noexcept override;
  /// From each motor's balance J theta_ddot = eta tau - b theta_dot - r T (theta = (L0 - l) / r):
  /// negative where the model's rigid cable would have to push (see negative_tension_steps()).
  Vec4 cable_tension_N() const noexcept override;
  MotorReading read_motors() noexcept override;
  std::optional<ImuSample> read_imu() noexcept override { return std::nullopt; }
  bool diverged() const noexcept override;
  double spool_radius_m() const noexcept override { return model_.params().spool_radius_m; }
  double torque_limit_Nm() const noexcept override { return motors_.torque_limit_Nm; }

  /// d(t), task space.
  Vec3 disturbance_mps2(double t_s) const noexcept;
  /// q_ddot at (q, q_dot, t) under the held torque command.
  Vec3 acceleration(const Vec3& q, const Vec3& q_dot, double t_s) const noexcept;
  /// Kinetic (disks, rod and motors) + elastic + gravitational energy, from the potential itself
  /// (not from potential_force): with damping and disturbance off, and zero torque, it is conserved.
  double mechanical_energy_J() const noexcept;

  const Vec3& configuration() const noexcept { return q_; }
  const Vec3& configuration_rate() const noexcept { return q_dot_; }
  double time_s() const noexcept { return t_s_; }
  std::uint64_t torque_clamps() const noexcept { return torque_clamps_; }
  /// Substeps that began with a cable in compression: the rigid-cable model is wrong there.
  std::uint64_t negative_tension_steps() const noexcept { return negative_tension_steps_; }

 private:
  Vec4 tension_N(const Vec3& q_dot, const Vec3& q_ddot) const noexcept;
  void rk4(double h) noexcept;

  model::NominalModel model_;
  NominalPlantParams params_;
  plant::MotorParams motors_;
  double efficiency_;
  Mat3 damping_;               ///< structural + motor viscous, constant
  double encoder_step_rad_;
  Vec3 q_ = Vec3::Zero(), q_dot_ = Vec3::Zero();
  double t_s_ = 0.0;
  Vec4 torque_Nm_ = Vec4::Zero();
  bool disturbance_on_ = true;
  std::uint64_t torque_clamps_ = 0;
  std::uint64_t negative_tension_steps_ = 0;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};
};

}  // namespace cdcr::study
