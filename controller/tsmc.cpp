#include <cmath>

#include "controller/algorithms.hpp"
#include "controller/sliding_math.hpp"

namespace cdcr::control {

void TsmcController::configure_algorithm(const ControllersParams& controllers) { params_ = controllers.tsmc; }

Vec3 TsmcController::law(const Vec3& e_cm, const Vec3& e_dot_cmps, const Vec3& a_d_ddot_cmps2,
                         Vec3& s_cmps) const noexcept {
  const TsmcParams& p = params_;
  const double mn = static_cast<double>(p.m) / p.n, pq = static_cast<double>(p.p) / p.q;
  Vec3 a_cmd;
  for (int i = 0; i < 3; ++i) {
    const double e = e_cm(i), ed = e_dot_cmps(i);
    // |x|^k = |x|^(k-1) |x|: two pow calls per axis instead of four (both exponents minus one are > 0).
    const double e_pow = std::pow(std::abs(e), mn - 1.0), ed_pow = std::pow(std::abs(ed), pq - 1.0);
    const double s = ed + p.beta1 * std::copysign(e_pow * std::abs(e), e) + p.beta2 * std::copysign(ed_pow * std::abs(ed), ed);
    s_cmps(i) = s;
    // s_dot = e_ddot + beta1 (m/n) |e|^(m/n-1) e_dot + beta2 (p/q) |e_dot|^(p/q-1) e_ddot
    // (both exponents minus one are positive, so the derivative is finite at e = 0 and e_dot = 0).
    // Setting s_dot = -k_m s - k_n sgn(s) and solving for e_ddot:
    //   e_ddot = (-k_m s - k_n sgn(s) - beta1 (m/n) |e|^(m/n-1) e_dot) / (1 + beta2 (p/q) |e_dot|^(p/q-1)),
    // and a_ddot_cmd = a_d_ddot - e_ddot. The denominator is >= 1: no singularity.
    const double numerator = -p.k_m * s - p.k_n * sgn(s) - p.beta1 * mn * e_pow * ed;
    const double e_ddot = numerator / (1.0 + p.beta2 * pq * ed_pow);
    a_cmd(i) = a_d_ddot_cmps2(i) - e_ddot;
  }
  return a_cmd;
}

void TsmcController::reset_state(const CycleState&) noexcept {
  offset_cmps2_.setZero();
  decay_armed_ = false;
}

void TsmcController::take_over(const ControllerState&, const CycleState& c, const Vec3& target_force_N) noexcept {
  Vec3 s;
  offset_cmps2_ = acceleration_for_force(c, target_force_N) - law(c.e_cm, c.e_dot_cmps, c.a_d_ddot_cmps2, s);
  decay_armed_ = false;
}

AlgorithmCommand TsmcController::step(const CycleState& c, double dt_s) noexcept {
  if (decay_armed_) offset_cmps2_ *= std::exp(-dt_s / params_.handover_decay_s);
  decay_armed_ = true;
  AlgorithmCommand cmd;
  cmd.a_ddot_cmd_cmps2 = law(c.e_cm, c.e_dot_cmps, c.a_d_ddot_cmps2, cmd.s_cmps) + offset_cmps2_;
  return cmd;
}

void TsmcController::export_algorithm_state(ControllerState& state) const noexcept {
  state.integral_cmps.setZero();  // no integral term
  state.has_weights = false;
}

}  // namespace cdcr::control
