#pragma once
/// @file
/// The controller's nominal model of the robot: ONE constant-curvature segment with axial compression.
/// It is deliberately simpler than the plant (six rigid disks, discrete rod, springs, cables, motors,
/// water): the difference is the "model error" part of the paper's lumped uncertainty F (eq. 4).
///
/// Configuration q = (theta_x, theta_y, L): the bending vector (bending angle theta = |(theta_x,
/// theta_y)|, bending plane at atan2(theta_y, theta_x) from +x) and the arc length L of the backbone.
/// This chart is smooth through the straight pose (theta = 0), unlike (theta, phi).

#include <array>
#include <numbers>

#include "model/types.hpp"

namespace cdcr::model {

struct NominalParams {
  double rest_length_m = 0.30;             ///< L0, the unloaded backbone length
  double cable_radius_m = 0.025;           ///< distance of every cable hole from the backbone axis
  /// Angle of cable i's hole from +x about +z (cable 0 on +x, 1 on +y, 2 on -x, 3 on -y).
  std::array<double, kNumCables> cable_angle_rad{0.0, std::numbers::pi / 2, std::numbers::pi,
                                                 3 * std::numbers::pi / 2};
  /// k_b: generalized bending torque = k_b * theta. Default from the rig's design: six gaps in series,
  /// each the rubber's E I / 0.05 m plus four 600 N/m springs at 24 mm (0.721 N m/rad per gap) / 6.
  double bending_stiffness_Nm_per_rad = 0.120;
  /// k_a: axial force = k_a * (L0 - L); rubber E A / 0.05 m + 4 x 600 N/m per gap, six in series.
  double axial_stiffness_N_per_m = 1185.0;
  double bending_damping_Nms_per_rad = 0.01;
  double axial_damping_Ns_per_m = 2.0;
  double moving_mass_kg = 0.11;            ///< six 14 g disks + the 26 g rod, lumped at mass_points along the arc
  int mass_points = 6;                     ///< equally spaced at fractions k/n, k = 1..n
  double net_weight_N = 1.08;              ///< weight the model believes in (in air; water is uncertainty), along -z
  /// The motors move with the cables (motor angle = (L0 - l_i) / spool radius), so their output-side
  /// inertia is part of the robot's: J / r^2 = 4.4 kg per cable for 1e-3 kg m^2 on a 15 mm spool,
  /// far more than the 0.11 kg of disks. Leaving it out makes I_hat wrong by two orders of magnitude.
  double motor_inertia_kg_m2 = 1.0e-3;     ///< per motor, output side (rotor x gear ratio^2 + spool)
  double motor_viscous_friction_Nms_per_rad = 0.02;
  double spool_radius_m = kSpoolRadius_m;

  /// Throws std::invalid_argument naming the value and its limit.
  void validate() const;
  /// Its keys (config/archive.hpp): config::read_params<NominalParams>(section) reads them (the
  /// `model:` section), print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("rest_length_m", rest_length_m, "L0, unloaded backbone length, m (ours)");
    a.visit("cable_radius_m", cable_radius_m, "cable holes' distance from the axis, m (ours)");
    a.visit("cable_angle_rad", cable_angle_rad, "cable i's hole at this angle from +x about +z, rad (ours)");
    a.visit("bending_stiffness_Nm_per_rad", bending_stiffness_Nm_per_rad,
            "k_b, N m/rad: six gaps in series of (rubber E I / 0.05 m + four 600 N/m springs at 24 mm) (ours)");
    a.visit("axial_stiffness_N_per_m", axial_stiffness_N_per_m,
            "k_a, N/m: six gaps in series of (rubber E A / 0.05 m + 4 x 600 N/m) (ours)");
    a.visit("bending_damping_Nms_per_rad", bending_damping_Nms_per_rad, "bending damping, N m s/rad (ours)");
    a.visit("axial_damping_Ns_per_m", axial_damping_Ns_per_m, "axial damping, N s/m (ours)");
    a.visit("moving_mass_kg", moving_mass_kg, "six 14 g PLA disks + the 26 g rubber rod, kg (ours)");
    a.visit("mass_points", mass_points, "n: the moving mass lumped at arc fractions k/n, k = 1..n (ours)");
    a.visit("net_weight_N", net_weight_N, "weight in air, along -z, N; buoyancy is left to the uncertainty F (ours)");
    a.visit("motor_inertia_kg_m2", motor_inertia_kg_m2,
            "per motor, output side: it moves with the cables (J/r^2 = 4.4 kg per cable), kg m^2 (ours)");
    a.visit("motor_viscous_friction_Nms_per_rad", motor_viscous_friction_Nms_per_rad,
            "per motor, output side, N m s/rad (ours)");
    a.visit("spool_radius_m", spool_radius_m,
            "motor spool radius, m: cable length = rest length - radius * angle (ours)");
  }
};

/// Task-space dynamics at one state (the paper's eq. 4 without F): I_hat a_ddot + K_hat a_dot + G_hat = T0.
struct TaskDynamics {
  Mat3 I_hat = Mat3::Identity();           ///< task-space inertia, kg
  Vec3 K_hat_a_dot_N = Vec3::Zero();       ///< Coriolis, centrifugal and damping force, N (K_hat(a, a_dot) a_dot)
  Vec3 G_hat_N = Vec3::Zero();             ///< elastic and gravity force, N
};

/// Immutable model; every const method is real-time safe (noexcept, no allocation).
class NominalModel {
 public:
  /// Not real-time safe: validates (throws std::invalid_argument) and precomputes.
  explicit NominalModel(const NominalParams& params);

  const NominalParams& params() const noexcept { return params_; }

  /// Position of the backbone point at arc fraction f in [0, 1] (f = 1 is the tip), world frame.
  Vec3 point_position(const Vec3& q, double fraction) const noexcept;
  /// d point_position / dq, analytic.
  Mat3 point_jacobian(const Vec3& q, double fraction) const noexcept;
  Vec3 tip_position(const Vec3& q) const noexcept { return point_position(q, 1.0); }
  Mat3 tip_jacobian(const Vec3& q) const noexcept { return point_jacobian(q, 1.0); }

  /// Closed-form inverse kinematics. Returns false (q untouched) if no constant-curvature arc with
  /// bending angle below pi reaches p_WT (p_WT at the base, or z <= 0 with the tip beside the axis).
  bool configuration_from_tip(const Vec3& p_WT_m, Vec3& q) const noexcept;

  /// Cable path lengths l_i = L - r (theta_x cos(alpha_i) + theta_y sin(alpha_i)).
  Vec4 cable_lengths(const Vec3& q) const noexcept;
  /// dl/dq (constant for this model).
  const Mat43& cable_jacobian() const noexcept { return cable_jacobian_; }
  /// Least-squares inverse of cable_lengths (exact when the lengths are consistent).
  Vec3 configuration_from_cable_lengths(const Vec4& lengths_m) const noexcept;

  /// Generalized force that cable tensions produce: tau_q = -(dl/dq)^T T.
  Vec3 generalized_force(const Vec4& tension_N) const noexcept { return -cable_jacobian_.transpose() * tension_N; }

  /// Configuration-space terms: M(q) and the generalized elastic + gravity force.
  Mat3 mass_matrix(const Vec3& q) const noexcept;
  Vec3 potential_force(const Vec3& q) const noexcept;

  /// The Coriolis and centrifugal generalized force C(q, q_dot) q_dot = M_dot q_dot - 1/2 grad_q(q_dot^T
  /// M q_dot), by central differences of mass_matrix(): a reference independent of the controllers'
  /// closed form (controller/nominal_dynamics.hpp), for simulations of this model and tests.
  Vec3 coriolis_by_differences(const Vec3& q, const Vec3& q_dot) const noexcept;

  /// Task-space I_hat, K_hat a_dot and G_hat at configuration q with rate q_dot.
  TaskDynamics task_dynamics(const Vec3& q, const Vec3& q_dot) const noexcept;

 private:
  NominalParams params_;
  Mat43 cable_jacobian_;
};

}  // namespace cdcr::model
