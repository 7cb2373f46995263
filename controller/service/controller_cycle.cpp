// The controller service's logic without DDS: its configuration and ControllerCycle (a cycle's
// inputs checked, stood in for or held, the controller stepped). The DDS side is controller_service.cpp.
#include "controller/service/controller_service.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include <spdlog/spdlog.h>

#include "controller/controller_params.hpp"
#include "config/archive.hpp"
#include "services/controller_names.hpp"

namespace cdcr::control {
namespace {

template <std::size_t M>
bool finite(const std::array<double, M>& a) noexcept {
  for (const double x : a)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

ControllerServiceConfig ControllerServiceConfig::from_config(const config::ConfigFile& file) {
  ControllerServiceConfig c;
  c.settings = config::read_params<ControllerServiceSettings>(file.section("controller_service"));
  c.model = config::read_params<model::NominalParams>(file.section("model"));
  c.controllers = config::read_params<ControllersParams>(file.section("controllers"));
  return c;
}

std::string ControllerServiceConfig::print() const {
  return config::ConfigPrinter()
      .add("controller_service", settings)
      .add("model", model)
      .add("controllers", controllers)
      .text();
}

std::uint32_t algorithm_code(std::string_view algorithm) {
  if (algorithm == "tsmc") return msg::ALGORITHM_TSMC;
  if (algorithm == "fnitsmc") return msg::ALGORITHM_FNITSMC;
  if (algorithm == "ann-fnitsmc") return msg::ALGORITHM_ANN_FNITSMC;
  if (algorithm == "pid") return msg::ALGORITHM_PID;
  throw std::invalid_argument("algorithm '" + std::string(algorithm) + "' is not one of tsmc, fnitsmc, ann-fnitsmc, pid");
}

ControllerCycle::ControllerCycle(std::string_view algorithm, std::uint32_t wire_id,
                                 const ControllerServiceConfig& config)
    : wire_id_(wire_id), algorithm_(algorithm_code(algorithm)), settings_(config.settings), model_(config.model),
      controller_(make_controller(algorithm)) {
  controller_->configure(model_, config.controllers);
  // Until the first computed cycle, "the last tensions" are the pretension floor: what the bridge
  // itself holds without a controller.
  out_.tension_N = Vec4::Constant(config.controllers.allocation.pretension_N);
  out_.status = UpdateStatus::kNotActive;
  lifecycle_ = msg::LIFECYCLE_INACTIVE;
}

const char* ControllerCycle::check_reference(const msg::Reference& r) const noexcept {
  if (!std::isfinite(r.t_s()) || !finite(r.p_WT_m()) || !finite(r.v_WT_mps()) || !finite(r.a_WT_mps2()))
    return "non-finite value";
  const Vec3 p = vec3(r.p_WT_m());
  if (p.norm() > model_.params().rest_length_m) return "farther from the base than the backbone is long";
  Vec3 q;
  if (!model_.configuration_from_tip(p, q)) return "outside the nominal model's reach";
  return nullptr;
}

void ControllerCycle::hold(std::uint64_t cycle, std::uint32_t status, msg::CableCmd& out) noexcept {
  out.update_status(status);
  put(out.tension_N(), out_.tension_N);
  put(out.task_force_N(), out_.task_force_N);
  put(out.nn_estimate_N(), out_.nn_estimate_N);
  put(out.sliding_surface_cmps(), out_.sliding_surface_cmps);
  continuity_ = false;   // the controller skipped this cycle: the next computed one re-activates
  counters_.last_cycle = cycle;
  ++counters_.cycles_total;
}

template <class T>
const T* ControllerCycle::stand_in(std::uint64_t cycle, const T* in, T& newest, bool& have_newest) noexcept {
  if (in != nullptr) {
    newest = *in;
    have_newest = true;
    return in;
  }
  const std::uint64_t k = newest.header().cycle();
  if (settings_.stale_input_max_cycles <= 0 || !have_newest || k >= cycle ||
      cycle - k > static_cast<std::uint64_t>(settings_.stale_input_max_cycles))
    return nullptr;
  ++counters_.stale_inputs_total;
  return &newest;
}

void ControllerCycle::step(std::uint64_t cycle, const msg::TipState* tip, const msg::Reference* reference,
                           const msg::MotorState* motor, const msg::ActiveController* active,
                           msg::CableCmd& out) noexcept {
  tip = stand_in(cycle, tip, newest_tip_, have_tip_);
  reference = stand_in(cycle, reference, newest_reference_, have_reference_);
  if (const msg::MotorState* m = stand_in(cycle, motor, newest_motor_, have_motor_); m != nullptr && m != motor) {
    // A stand-in motor_state: the plant's clock of cycle k is the stale one's advanced by the cycles it lags.
    stale_motor_ = *m;
    stale_motor_.t_s(m->t_s() + static_cast<double>(cycle - m->header().cycle()) * settings_.period_s);
    motor = &stale_motor_;
  }
  out.controller_id(wire_id_);
  out.header().cycle(cycle);
  out.header().origin_stamp_ns(tip != nullptr ? tip->header().origin_stamp_ns()
                                              : (motor != nullptr ? motor->header().origin_stamp_ns() : 0));
  last_rejection_ = "";

  // Role (docs/services.md): named active from effective_cycle on, or the bridge applies my commands
  // (it fell back to me, or it still applies mine while a switch away from me completes).
  const bool named_me =
      active != nullptr && active->active_id() == wire_id_ && cycle >= active->effective_cycle();
  const bool applied_me = motor != nullptr && motor->applied_controller_id() == wire_id_;
  const bool is_active = named_me || applied_me;
  role_ = is_active ? msg::ROLE_ACTIVE : msg::ROLE_SHADOW;
  out.role(role_);

  if (tip == nullptr || reference == nullptr || motor == nullptr) {
    ++counters_.input_deadline_misses_total;
    ++counters_.invalid_inputs_total;
    last_rejection_ = "an input of the cycle is missing";
    hold(cycle, msg::UPDATE_INVALID_INPUT, out);
    return;
  }
  if (reference->trajectory_id() == 0) {
    // Idle or e-stop: nothing to track. The first valid reference activates afresh.
    ++counters_.not_active_total;
    activated_ = false;
    after_idle_ = true;
    lifecycle_ = msg::LIFECYCLE_INACTIVE;
    hold(cycle, msg::UPDATE_NOT_ACTIVE, out);
    return;
  }
  if (const char* why = check_reference(*reference); why != nullptr) {
    ++counters_.rejected_references_total;
    ++counters_.invalid_inputs_total;
    last_rejection_ = why;
    hold(cycle, msg::UPDATE_INVALID_INPUT, out);
    return;
  }
  if ((tip->status_flags() & msg::TIP_VALID) == 0) {
    ++counters_.invalid_inputs_total;
    last_rejection_ = "tip state not valid";
    hold(cycle, msg::UPDATE_INVALID_INPUT, out);
    return;
  }

  ControlInput in;
  in.t_s = motor->t_s();   // the plant's clock of cycle k
  in.p_WT_m = vec3(tip->p_WT_m());
  in.v_WT_mps = vec3(tip->v_WT_mps());
  in.reference.p_m = vec3(reference->p_WT_m());
  in.reference.v_mps = vec3(reference->v_WT_mps());
  in.reference.a_mps2 = vec3(reference->a_WT_mps2());

  double dt_s = settings_.period_s;
  // A skipped cycle or two (wall clock: no more than the stand-in age, while the bridge stood in this
  // controller's previous command) continues the controller with dt from the clock; a longer gap,
  // or any in lockstep, re-activates it with a handover from what the bridge applied.
  const bool gap = !continuity_ || cycle <= last_computed_cycle_ ||
                   cycle - last_computed_cycle_ > 1 + static_cast<std::uint64_t>(settings_.stale_input_max_cycles);
  if (have_last_t_ && !gap) {
    const double diff = in.t_s - last_t_s_;
    if (diff > 0.0 && diff <= kMaxDt_s)
      dt_s = diff;
    else
      ++counters_.dt_fallbacks_total;
  }

  const bool became_active = is_active && !was_active_;
  if (!activated_ || gap || became_active) {
    // Fresh on the first valid cycle after idle, and after start-up unless the bridge is applying this
    // controller's commands already (a restart mid-run); otherwise a handover from what the bridge
    // applied in cycle k-1 plus this controller's own learned weights, so T0 continues where the
    // motors are.
    const bool fresh = !activated_ && (after_idle_ || !(applied_me && motor->bridge_mode() == msg::BRIDGE_APPLYING));
    controller_->deactivate();
    if (fresh) {
      controller_->activate(in, nullptr);
    } else {
      ControllerState handover = controller_->export_state();
      handover.valid = true;
      handover.last_task_force_N = vec3(motor->applied_task_force_N());
      handover.last_tension_N = vec4(motor->applied_tension_N());
      controller_->activate(in, &handover);
      ++counters_.handovers_total;
    }
    ++counters_.activations_total;
    activated_ = true;
    after_idle_ = false;
    dt_s = settings_.period_s;   // a (re)activated controller has no interval behind it
  }
  lifecycle_ = msg::LIFECYCLE_ACTIVE;

  const UpdateStatus status = controller_->update(in, dt_s, out_);
  ++counters_.updates_total;
  if (status == UpdateStatus::kTensionSaturated) ++counters_.saturations_total;
  const bool bad = status == UpdateStatus::kInvalidInput || status == UpdateStatus::kUnreachable ||
                   status == UpdateStatus::kNotActive;
  if (bad) ++counters_.invalid_inputs_total;
  out.update_status(static_cast<std::uint32_t>(status));
  put(out.tension_N(), out_.tension_N);
  put(out.task_force_N(), out_.task_force_N);
  put(out.nn_estimate_N(), out_.nn_estimate_N);
  put(out.sliding_surface_cmps(), out_.sliding_surface_cmps);
  continuity_ = !bad;
  last_computed_cycle_ = cycle;
  have_last_t_ = true;
  last_t_s_ = in.t_s;
  was_active_ = is_active;
  counters_.last_cycle = cycle;
  ++counters_.cycles_total;
}

}  // namespace cdcr::control
