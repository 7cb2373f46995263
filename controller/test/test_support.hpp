#pragma once
// Test fixtures: the paper's trajectories, an IDEAL plant (the nominal model itself, integrated with
// RK4 in configuration space) and a closed-loop runner.

#include <cmath>
#include <functional>
#include <memory>
#include <numbers>

#include <Eigen/LU>

#include "controller/controller.hpp"
#include "model/nominal_model.hpp"

namespace cdcr::control::test {

/// Eq. 35 in SI: x = 0.2 cos(pi t / 50), y = 0.2 sin(pi t / 50), z = 0.1.
inline ReferenceSample circle(double t) {
  const double w = std::numbers::pi / 50.0, r = 0.2;
  ReferenceSample s;
  s.p_m << r * std::cos(w * t), r * std::sin(w * t), 0.1;
  s.v_mps << -r * w * std::sin(w * t), r * w * std::cos(w * t), 0.0;
  s.a_mps2 << -r * w * w * std::cos(w * t), -r * w * w * std::sin(w * t), 0.0;
  return s;
}

/// Eq. 36 (cm in the paper), returned in SI.
inline ReferenceSample spiral(double t) {
  const double k = 2.0 / 11.0, w = 0.8, c = std::cos(w * t), s = std::sin(w * t);
  ReferenceSample r;
  r.p_m << k * (t + 20) * c, 5 + k * (t + 15) * s, 25 - 0.1 * (t + 20);
  r.v_mps << k * c - k * (t + 20) * w * s, k * s + k * (t + 15) * w * c, -0.1;
  r.a_mps2 << -2 * k * w * s - k * (t + 20) * w * w * c, 2 * k * w * c - k * (t + 15) * w * w * s, 0.0;
  r.p_m /= 100.0;
  r.v_mps /= 100.0;
  r.a_mps2 /= 100.0;
  return r;
}

/// M(q) q_ddot = tau(T) - C(q, q_dot) q_dot - D q_dot - P(q) - J^T F_dist, with M(q) and D including the
/// motors' reflected inertia and viscous friction (mass_matrix() has the former; D is written out here). The Coriolis term comes from
/// the Lagrangian directly, C q_dot = M_dot q_dot - 1/2 d/dq (q_dot^T M q_dot), by finite differences of
/// mass_matrix() (a formulation independent of the model's own task_dynamics()).
class IdealPlant {
 public:
  IdealPlant(const model::NominalModel& model, const Vec3& q0) : model_(model), q_(q0), q_dot_(Vec3::Zero()) {}

  /// Lumped task-space uncertainty F(t) (eq. 4), N.
  std::function<Vec3(double)> disturbance_N = [](double) { return Vec3::Zero(); };
  /// Without it the plant is cheaper and the (small, speed-squared) Coriolis force becomes part of
  /// the lumped uncertainty; used only for the long run.
  bool coriolis = true;

  void step(const Vec4& tension_N, double t, double dt) {
    auto f = [&](const Vec3& q, const Vec3& qd, double time, Vec3& qdd) { qdd = accel(q, qd, tension_N, time); };
    Vec3 a1, a2, a3, a4;
    f(q_, q_dot_, t, a1);
    const Vec3 q2 = q_ + 0.5 * dt * q_dot_, v2 = q_dot_ + 0.5 * dt * a1;
    f(q2, v2, t + 0.5 * dt, a2);
    const Vec3 q3 = q_ + 0.5 * dt * v2, v3 = q_dot_ + 0.5 * dt * a2;
    f(q3, v3, t + 0.5 * dt, a3);
    const Vec3 q4 = q_ + dt * v3, v4 = q_dot_ + dt * a3;
    f(q4, v4, t + dt, a4);
    q_ += dt / 6.0 * (q_dot_ + 2 * v2 + 2 * v3 + v4);
    q_dot_ += dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4);
  }

  /// Semi-implicit (symplectic) Euler: one force evaluation per step, for long runs. Stable at 1 ms:
  /// with the motors' reflected inertia the stiffest (axial) mode has omega dt ~ 0.008 << 2 and the
  /// fastest damping rate (motor friction over motor inertia, b / J = 20 /s) gives 0.02 per step.
  void step_symplectic(const Vec4& tension_N, double t, double dt) {
    q_dot_ += dt * accel(q_, q_dot_, tension_N, t);
    q_ += dt * q_dot_;
  }

  Vec3 tip() const { return model_.tip_position(q_); }
  Vec3 tip_velocity() const { return model_.tip_jacobian(q_) * q_dot_; }
  const Vec3& q() const { return q_; }

 private:
  Vec3 accel(const Vec3& q, const Vec3& qd, const Vec4& tension_N, double t) const {
    const auto& p = model_.params();
    // Structural damping plus the motors' viscous friction reflected through the spools,
    // (b_motor / r^2) C^T C q_dot (C = dl/dq), as the nominal model has it since it carries the motors.
    const Mat43& cable = model_.cable_jacobian();
    const double r2 = p.spool_radius_m * p.spool_radius_m;
    const Vec3 damping = Vec3(p.bending_damping_Nms_per_rad * qd.x(), p.bending_damping_Nms_per_rad * qd.y(),
                              p.axial_damping_Ns_per_m * qd.z()) +
                         (p.motor_viscous_friction_Nms_per_rad / r2) * (cable.transpose() * (cable * qd));
    Vec3 rhs = model_.generalized_force(tension_N) - damping - model_.potential_force(q) -
               model_.tip_jacobian(q).transpose() * disturbance_N(t);
    if (coriolis) rhs -= coriolis_force(q, qd);
    return model_.mass_matrix(q).lu().solve(rhs);
  }

  Vec3 coriolis_force(const Vec3& q, const Vec3& qd) const { return model_.coriolis_by_differences(q, qd); }

  const model::NominalModel& model_;
  Vec3 q_, q_dot_;
};

struct RunResult {
  double mean_error_cm = 0.0;
  double max_error_cm = 0.0;
  double final_error_cm = 0.0;      ///< mean over the last second
  double tension_variation_N = 0.0; ///< sum over cycles of ||T_k - T_(k-1)||_1
  int bad_status = 0;               ///< cycles with kUnreachable / kInvalidInput / kNotActive
  int saturated = 0;
};

/// Closed loop from rest at ref(0) + offset: activate, then update at every period (the first with
/// the activation input), the plant integrated by RK4 with `substeps` steps per period; `fast` (long
/// runs) switches to symplectic Euler without the Coriolis force.
inline RunResult run_closed_loop(Controller& ctrl, const model::NominalModel& model,
                                 const std::function<ReferenceSample(double)>& ref, double duration_s,
                                 double period_s, const Vec3& offset_m,
                                 const std::function<Vec3(double)>& disturbance = nullptr, int substeps = 1,
                                 const std::function<void(double, const ControlOutput&)>& observe = nullptr,
                                 bool fast = false) {
  Vec3 q0;
  if (!model.configuration_from_tip(ref(0.0).p_m + offset_m, q0)) throw std::runtime_error("start unreachable");
  IdealPlant plant(model, q0);
  if (disturbance) plant.disturbance_N = disturbance;
  plant.coriolis = !fast;
  RunResult r;
  const int steps = static_cast<int>(std::lround(duration_s / period_s));
  const int last_second = static_cast<int>(std::lround(1.0 / period_s));
  Vec4 prev = Vec4::Zero();
  double sum = 0.0, final_sum = 0.0;
  for (int k = 0; k < steps; ++k) {
    const double t = k * period_s;
    ControlInput in;
    in.t_s = t;
    in.p_WT_m = plant.tip();
    in.v_WT_mps = plant.tip_velocity();
    in.reference = ref(t);
    if (k == 0) ctrl.activate(in, nullptr);
    ControlOutput out;
    const UpdateStatus st = ctrl.update(in, period_s, out);
    if (st == UpdateStatus::kTensionSaturated) ++r.saturated;
    if (st != UpdateStatus::kOk && st != UpdateStatus::kTensionSaturated) ++r.bad_status;
    if (observe) observe(t, out);
    const double err_cm = 100.0 * (in.reference.p_m - in.p_WT_m).norm();
    sum += err_cm;
    r.max_error_cm = std::max(r.max_error_cm, err_cm);
    if (k >= steps - last_second) final_sum += err_cm;
    if (k > 0) r.tension_variation_N += (out.tension_N - prev).lpNorm<1>();
    prev = out.tension_N;
    for (int j = 0; j < substeps; ++j) {
      const double h = period_s / substeps;
      if (fast)
        plant.step_symplectic(out.tension_N, t + j * h, h);
      else
        plant.step(out.tension_N, t + j * h, h);
    }
  }
  r.mean_error_cm = sum / steps;
  r.final_error_cm = final_sum / std::min(steps, last_second);
  return r;
}

inline std::unique_ptr<Controller> configured(std::string_view algorithm, const model::NominalModel& model,
                                              const ControllersParams& controllers = ControllersParams{}) {
  auto c = make_controller(algorithm);
  c->configure(model, controllers);
  return c;
}

}  // namespace cdcr::control::test
