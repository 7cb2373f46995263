#include "controller/algorithms.hpp"

namespace cdcr::control {

void PidController::configure_algorithm(const ControllersParams& controllers) { params_ = controllers.pid; }

void PidController::reset_state(const CycleState&) noexcept {
  integral_cm_s_.setZero();
  pending_cm_.setZero();
}

void PidController::take_over(const ControllerState&, const CycleState& c, const Vec3& target_force_N) noexcept {
  const PidParams& p = params_;
  pending_cm_.setZero();
  if (p.ki_per_s3 <= 0.0) {  // no integral to set: the handover cannot be bumpless
    integral_cm_s_.setZero();
    return;
  }
  const Vec3 r = acceleration_for_force(c, target_force_N) - c.a_d_ddot_cmps2 - p.kp_per_s2 * c.e_cm -
                 p.kd_per_s * c.e_dot_cmps;
  // The clamp wins over bumplessness: a handover needing more integral than the limit starts at the limit.
  integral_cm_s_ = (r / p.ki_per_s3).cwiseMax(-p.integral_limit_cm_s).cwiseMin(p.integral_limit_cm_s);
}

AlgorithmCommand PidController::step(const CycleState& c, double dt_s) noexcept {
  const PidParams& p = params_;
  integral_cm_s_ = (integral_cm_s_ + dt_s * pending_cm_).cwiseMax(-p.integral_limit_cm_s).cwiseMin(p.integral_limit_cm_s);
  AlgorithmCommand cmd;
  cmd.a_ddot_cmd_cmps2 =
      c.a_d_ddot_cmps2 + p.kp_per_s2 * c.e_cm + p.kd_per_s * c.e_dot_cmps + p.ki_per_s3 * integral_cm_s_;
  pending_cm_ = c.e_cm;
  return cmd;
}

void PidController::after_allocation(const Shortfall& shortfall) noexcept {
  if (shortfall.saturated) pending_cm_.setZero();  // conditional integration: do not integrate into saturation
}

void PidController::export_algorithm_state(ControllerState& state) const noexcept {
  state.integral_cmps = integral_cm_s_;  // PID: the integral of e, cm s
  state.has_weights = false;
}

}  // namespace cdcr::control
