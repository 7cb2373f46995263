#include "controller/algorithms.hpp"
#include "controller/sliding_math.hpp"

namespace cdcr::control {

// ---- FnitsmcLaw ------------------------------------------------------------------------------------

void FnitsmcLaw::reset(const Vec3& e_dot_cmps) noexcept {
  integral_cmps_ = -e_dot_cmps;
  pending_cmps2_.setZero();
}

Vec3 FnitsmcLaw::power_terms(const Vec3& e_cm, const Vec3& e_dot_cmps) const noexcept {
  const FnitsmcParams& p = params_;
  Vec3 terms;
  for (int i = 0; i < 3; ++i)
    terms(i) = p.phi1 * lambda1_(e_cm(i)) + p.phi2 * lambda2_(e_dot_cmps(i));
  return terms;
}

Vec3 FnitsmcLaw::evaluate(const Vec3& e_cm, const Vec3& e_dot_cmps, const Vec3& a_d_ddot_cmps2,
                          Vec3& s_cmps) noexcept {
  const FnitsmcParams& p = params_;
  const Vec3 terms = power_terms(e_cm, e_dot_cmps);
  s_cmps = e_dot_cmps + integral_cmps_;
  // With a_ddot = a_ddot_cmd: e_ddot = -(terms + k_m s + k_n sigmoid(s)), so s_dot = e_ddot + terms
  // = -k_m s - k_n sigmoid(s): the reaching law (eq. 15).
  Vec3 a_cmd;
  for (int i = 0; i < 3; ++i)
    a_cmd(i) = a_d_ddot_cmps2(i) + terms(i) + p.k_m * s_cmps(i) + p.k_n * sigmoid(s_cmps(i), p.sigmoid_delta_cmps);
  pending_cmps2_ = terms;
  return a_cmd;
}

void FnitsmcLaw::back_calculate(const Vec3& e_cm, const Vec3& e_dot_cmps, const Vec3& a_d_ddot_cmps2,
                                const Vec3& a_target_cmps2) noexcept {
  const FnitsmcParams& p = params_;
  const Vec3 r = a_target_cmps2 - a_d_ddot_cmps2 - power_terms(e_cm, e_dot_cmps);
  for (int i = 0; i < 3; ++i)
    integral_cmps_(i) = invert_reaching_term(r(i), p.k_m, p.k_n, p.sigmoid_delta_cmps) - e_dot_cmps(i);
  pending_cmps2_.setZero();
}

// ---- FNITSMC ---------------------------------------------------------------------------------------

void FnitsmcController::configure_algorithm(const ControllersParams& controllers) {
  law_ = FnitsmcLaw(controllers.fnitsmc);
}

void FnitsmcController::reset_state(const CycleState& c) noexcept { law_.reset(c.e_dot_cmps); }

void FnitsmcController::take_over(const ControllerState&, const CycleState& c, const Vec3& target_force_N) noexcept {
  law_.back_calculate(c.e_cm, c.e_dot_cmps, c.a_d_ddot_cmps2, acceleration_for_force(c, target_force_N));
}

AlgorithmCommand FnitsmcController::step(const CycleState& c, double dt_s) noexcept {
  law_.advance(dt_s);
  AlgorithmCommand cmd;
  cmd.a_ddot_cmd_cmps2 = law_.evaluate(c.e_cm, c.e_dot_cmps, c.a_d_ddot_cmps2, cmd.s_cmps);
  return cmd;
}

void FnitsmcController::after_allocation(const Shortfall& shortfall) noexcept {
  if (shortfall.saturated) law_.hold_integral_along(shortfall.acceleration_cmps2);
}

void FnitsmcController::export_algorithm_state(ControllerState& state) const noexcept {
  state.integral_cmps = law_.integral_cmps();
  state.has_weights = false;
}

// ---- ANN-FNITSMC -----------------------------------------------------------------------------------

void AnnFnitsmcController::configure_algorithm(const ControllersParams& controllers) {
  params_ = controllers.ann_fnitsmc;
  law_ = FnitsmcLaw(params_.smc);
  ControlRbf::Centres centres;
  for (int j = 0; j < kRbfNodes; ++j) centres.col(j).setConstant(params_.rbf.centres[static_cast<std::size_t>(j)]);
  network_ = ControlRbf(centres, params_.rbf.width, params_.rbf.eta_f, params_.rbf.w_max);
}

ControlRbf::Input AnnFnitsmcController::network_input(const CycleState& c) const noexcept {
  ControlRbf::Input x;
  if (params_.rbf.input == RbfParams::Input::kState) {
    x << c.q.x(), c.q.y(), kCmPerM * (c.q.z() - model().params().rest_length_m), c.q_dot.x(), c.q_dot.y(),
        kCmPerM * c.q_dot.z();
  } else {
    x << c.e_cm, c.e_dot_cmps;
  }
  return x.cwiseQuotient(Eigen::Map<const ControlRbf::Input>(params_.rbf.input_scale.data()));
}

void AnnFnitsmcController::reset_state(const CycleState& c) noexcept {
  law_.reset(c.e_dot_cmps);
  network_.set_weights(RbfWeights::Zero());
  pending_h_.setZero();
  pending_s_cmps_.setZero();
}

void AnnFnitsmcController::take_over(const ControllerState& handover, const CycleState& c,
                                     const Vec3& target_force_N) noexcept {
  network_.set_weights(handover.has_weights ? handover.weights : RbfWeights::Zero());
  const Vec3 t_nn = network_.output(network_.activations(network_input(c)));
  law_.back_calculate(c.e_cm, c.e_dot_cmps, c.a_d_ddot_cmps2, acceleration_for_force(c, target_force_N - t_nn));
  pending_h_.setZero();
  pending_s_cmps_.setZero();
}

AlgorithmCommand AnnFnitsmcController::step(const CycleState& c, double dt_s) noexcept {
  law_.advance(dt_s);
  network_.adapt(pending_h_, pending_s_cmps_, dt_s);  // eq. 23 with last cycle's h and s (zero after activation)
  AlgorithmCommand cmd;
  const ControlRbf::Hidden h = network_.activations(network_input(c));
  cmd.nn_estimate_N = network_.output(h);
  cmd.a_ddot_cmd_cmps2 = law_.evaluate(c.e_cm, c.e_dot_cmps, c.a_d_ddot_cmps2, cmd.s_cmps);
  pending_h_ = h;
  pending_s_cmps_ = cmd.s_cmps;
  return cmd;
}

void AnnFnitsmcController::after_allocation(const Shortfall& shortfall) noexcept {
  if (!shortfall.saturated) return;
  // Along the shortfall the tensions did not follow T0, so s there measures the allocation, not the
  // uncertainty: neither integrate it nor learn from it (T_nn grows along s: W_dot = eta_f h s^T).
  law_.hold_integral_along(shortfall.acceleration_cmps2);
  FnitsmcLaw::remove_windup(pending_s_cmps_, shortfall.force_N);
}

void AnnFnitsmcController::export_algorithm_state(ControllerState& state) const noexcept {
  state.integral_cmps = law_.integral_cmps();
  state.has_weights = true;
  state.weights = network_.weights();
}

}  // namespace cdcr::control
