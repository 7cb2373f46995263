#pragma once
/// @file
/// The nominal model's task-space dynamics for the control cycle, in closed form and in one pass.
///
/// model::NominalModel::task_dynamics() evaluates M(q) seven times (once plus six central differences
/// for the Christoffel symbols) and the tip Jacobian three more times (J and a central difference for
/// J_dot q_dot): 52 sincos and 53 hypot calls per cycle, which made every controller update cost
/// ~2.5 us. Here the same quantities come from one sin/cos pair:
///  - the mass points sit at arc fractions k/n, so their bending angles are k theta / n and their
///    sines and cosines follow from sin/cos(theta / n) by the angle-addition recurrence;
///  - for point masses, the Christoffel form C(q, q_dot) q_dot = M_dot q_dot - 1/2 d/dq (q_dot^T M q_dot)
///    equals sum_k m_k J_k^T (J_dot_k q_dot) (the motors' reflected inertia is constant and adds
///    nothing), and J_dot_k q_dot is the second directional derivative of the point's position along
///    q_dot, written out analytically;
///  - every per-point term is a scalar multiple of I, theta theta^T, theta or theta_dot, so the sums
///    over the points are scalar sums; the tip is the last mass point (fraction 1), so J and
///    J_dot q_dot come out of the same loop.
/// The result matches NominalModel::task_dynamics() to round-off and finite-difference error
/// (controller/test/nominal_dynamics_test.cpp states the tolerance and checks it).

#include "model/nominal_model.hpp"
#include "model/types.hpp"

namespace cdcr::control {

/// What one control cycle needs from the nominal model at configuration q and tip velocity v_WT.
struct NominalCycle {
  Mat3 tip_jacobian = Mat3::Identity();  ///< J = d p_WT / dq
  Vec3 q_dot = Vec3::Zero();             ///< J^-1 v_WT
  model::TaskDynamics dyn;               ///< I_hat, K_hat a_dot, G_hat at (q, q_dot)
};

/// Closed-form, single-pass evaluation of the nominal model's dynamics. Every const method is
/// real-time safe (noexcept, no allocation). Copies the model's parameters: no reference is kept.
class NominalDynamics {
 public:
  /// The moving-mass points are fractions k / mass_points, k = 1..mass_points (at most this many).
  static constexpr int kMaxMassPoints = 64;

  NominalDynamics() = default;
  /// Reads the model's parameters once (no allocation); the model need not outlive this object.
  explicit NominalDynamics(const model::NominalModel& model) noexcept;

  /// The whole cycle: J(q), q_dot = J^-1 v_WT, then I_hat, K_hat a_dot and G_hat. Returns false
  /// (out partly written) when J is singular (|det J| <= 1e-12, the threshold the controller always
  /// used) or a result is not finite.
  bool evaluate(const Vec3& q, const Vec3& v_WT_mps, NominalCycle& out) const noexcept;

  /// Task-space dynamics at (q, q_dot), the drop-in equivalent of NominalModel::task_dynamics()
  /// (J is assumed invertible; a singular J gives non-finite entries).
  model::TaskDynamics task_dynamics(const Vec3& q, const Vec3& q_dot) const noexcept;

  /// Configuration-space terms, exposed for the analytic-vs-numeric tests.
  Mat3 tip_jacobian(const Vec3& q) const noexcept;
  Mat3 mass_matrix(const Vec3& q) const noexcept;
  /// Elastic + gravity generalized force.
  Vec3 potential_force(const Vec3& q) const noexcept;
  /// C(q, q_dot) q_dot: Coriolis and centrifugal generalized force, analytic.
  Vec3 coriolis_force(const Vec3& q, const Vec3& q_dot) const noexcept;
  /// J_dot q_dot of the tip, analytic.
  Vec3 tip_jacobian_rate_times(const Vec3& q, const Vec3& q_dot) const noexcept;

 private:
  /// C0(tau) = sin(t)/t and C1(tau) = (1 - cos t)/t^2 as functions of tau = t^2 (both smooth there),
  /// with their first and second derivatives in tau.
  struct Arc {
    double c0, c1, c0_d, c1_d, c0_dd, c1_dd;
  };
  /// arcs[k - 1] at the bending angle k theta / n of mass point k = 1..n: one sin/cos pair in all.
  void arcs(double theta, Arc* arcs) const noexcept;
  /// Configuration-space terms at q (and q_dot; without it coriolis_N and tip_bias_mps2 are zero).
  struct Sums {
    Mat3 mass;            ///< M(q), motors included
    Vec3 potential_N;     ///< elastic + gravity generalized force
    Vec3 coriolis_N;      ///< C(q, q_dot) q_dot
    Vec3 tip_bias_mps2;   ///< J_dot q_dot of the tip
  };
  Sums sums(const Vec3& q, const Vec3* q_dot, const Arc* arcs) const noexcept;
  model::TaskDynamics task_space(const Sums& sums, const Mat3& jac_inv, const Vec3& q_dot) const noexcept;

  int points_ = 1;
  double point_mass_kg_ = 0.0;
  double point_weight_N_ = 0.0;
  double bending_stiffness_ = 0.0, axial_stiffness_ = 0.0, rest_length_m_ = 0.0;
  Mat3 motor_mass_ = Mat3::Zero();     ///< (J_m / r^2) (dl/dq)^T (dl/dq), constant
  Mat3 damping_ = Mat3::Zero();        ///< structural + motor viscous damping, constant
};

}  // namespace cdcr::control
