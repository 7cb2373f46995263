#include "controller/task_space_controller.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace cdcr::control {
namespace {

bool finite(const ReferenceSample& r) noexcept { return r.p_m.allFinite() && r.v_mps.allFinite() && r.a_mps2.allFinite(); }

bool input_ok(const ControlInput& in) noexcept {
  return std::isfinite(in.t_s) && in.p_WT_m.allFinite() && in.v_WT_mps.allFinite() && finite(in.reference);
}

bool handover_ok(const ControllerState& h) noexcept {
  return h.valid && h.integral_cmps.allFinite() && h.weights.allFinite() && h.last_task_force_N.allFinite() &&
         h.last_tension_N.allFinite();
}

}  // namespace

void TaskSpaceController::configure(const model::NominalModel& model, const ControllersParams& controllers) {
  controllers.validate();   // built in code, not only from a file: the bounds hold either way
  configure_algorithm(controllers);
  allocator_.configure(model, controllers.allocation);
  model_ = &model;
  dynamics_ = NominalDynamics(model);
  active_ = initialised_ = has_handover_ = has_output_ = false;
  saturation_count_ = 0;
  last_output_ = ControlOutput{};
  last_output_.tension_N.setConstant(allocator_.params().pretension_N);
  last_output_.status = UpdateStatus::kNotActive;
}

void TaskSpaceController::activate(const ControlInput& first, const ControllerState* handover) noexcept {
  if (model_ == nullptr) return;  // not configured: stays inactive, update() answers kNotActive
  active_ = true;
  initialised_ = false;
  has_output_ = false;
  has_handover_ = handover != nullptr && handover_ok(*handover);
  const double floor = allocator_.params().pretension_N, ceiling = allocator_.params().max_tension_N;
  if (has_handover_) {
    handover_ = *handover;
    // The previous controller's output is what the motors hold until this one produces its own.
    last_output_.tension_N = handover_.last_tension_N.cwiseMax(floor).cwiseMin(ceiling);
    last_output_.task_force_N = handover_.last_task_force_N;
    has_output_ = true;
  }
  CycleState c;
  // An unusable first input defers the initialisation to the first good update().
  if (input_ok(first) && prepare(first, c)) initialise(c);
}

void TaskSpaceController::initialise(const CycleState& c) noexcept {
  if (has_handover_)
    take_over(handover_, c, handover_.last_task_force_N);
  else
    reset_state(c);
  initialised_ = true;
}

bool TaskSpaceController::prepare(const ControlInput& in, CycleState& c) const noexcept {
  if (!model_->configuration_from_tip(in.p_WT_m, c.q)) return false;
  NominalCycle cycle;
  if (!dynamics_.evaluate(c.q, in.v_WT_mps, cycle)) return false;  // singular J or non-finite dynamics
  c.tip_jacobian = cycle.tip_jacobian;
  c.q_dot = cycle.q_dot;
  c.dyn = cycle.dyn;
  c.e_cm = kCmPerM * (in.reference.p_m - in.p_WT_m);
  c.e_dot_cmps = kCmPerM * (in.reference.v_mps - in.v_WT_mps);
  c.a_d_ddot_cmps2 = kCmPerM * in.reference.a_mps2;
  return true;
}

Vec3 TaskSpaceController::acceleration_for_force(const CycleState& c, const Vec3& force_N) noexcept {
  // I_hat is symmetric positive definite (J^-T M J^-1).
  return kCmPerM * c.dyn.I_hat.llt().solve(force_N - c.dyn.K_hat_a_dot_N - c.dyn.G_hat_N);
}

UpdateStatus TaskSpaceController::update(const ControlInput& in, double dt_s, ControlOutput& out) noexcept {
  auto hold = [&](UpdateStatus status) {
    out = last_output_;
    out.status = status;
    return status;
  };
  if (!active_) return hold(UpdateStatus::kNotActive);
  if (!input_ok(in) || !std::isfinite(dt_s) || !(dt_s > 0.0)) return hold(UpdateStatus::kInvalidInput);
  CycleState c;
  if (!prepare(in, c)) return hold(UpdateStatus::kUnreachable);
  if (!initialised_) initialise(c);

  const AlgorithmCommand cmd = step(c, dt_s);
  const Vec3 task_force_N =
      c.dyn.I_hat * (cmd.a_ddot_cmd_cmps2 / kCmPerM) + c.dyn.K_hat_a_dot_N + c.dyn.G_hat_N + cmd.nn_estimate_N;
  // Only absurd (finite) feedback gets here with a non-finite force; the motors keep the last command.
  if (!task_force_N.allFinite()) return hold(UpdateStatus::kInvalidInput);

  const AllocationResult alloc = allocator_.allocate(c.tip_jacobian, task_force_N);
  Shortfall shortfall;
  if (alloc.saturated()) {
    // J^T T0 = tau_q = -C^T T: the force the clamped tensions deliver (J is regular: prepare() checked).
    const Vec3 delivered_N = c.tip_jacobian.transpose().partialPivLu().solve(model_->generalized_force(alloc.tension_N));
    shortfall.saturated = true;
    shortfall.force_N = delivered_N - task_force_N;
    shortfall.acceleration_cmps2 = kCmPerM * c.dyn.I_hat.llt().solve(shortfall.force_N);
  }
  after_allocation(shortfall);
  out.tension_N = alloc.tension_N;
  out.task_force_N = task_force_N;
  out.nn_estimate_N = cmd.nn_estimate_N;
  out.sliding_surface_cmps = cmd.s_cmps;
  out.status = alloc.saturated() ? UpdateStatus::kTensionSaturated : UpdateStatus::kOk;
  if (alloc.saturated()) ++saturation_count_;
  last_output_ = out;
  has_output_ = true;
  return out.status;
}

ControllerState TaskSpaceController::export_state() const noexcept {
  ControllerState state;
  state.valid = active_ && initialised_ && has_output_;
  if (!state.valid) return state;
  export_algorithm_state(state);
  state.last_task_force_N = last_output_.task_force_N;
  state.last_tension_N = last_output_.tension_N;
  return state;
}

}  // namespace cdcr::control
