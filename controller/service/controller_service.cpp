#include "controller/service/controller_service.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include <spdlog/spdlog.h>

#include "controller/controller_params.hpp"
#include "config/config.hpp"
#include "services/controller_names.hpp"
#include "services/record_batch.hpp"

namespace cdcr::control {
namespace {

template <std::size_t M>
bool finite(const std::array<double, M>& a) noexcept {
  for (const double x : a)
    if (!std::isfinite(x)) return false;
  return true;
}

/// Largest t_s step taken as a real control interval; beyond it (or <= 0) the nominal period is used.
constexpr double kMaxDt_s = 0.1;

}  // namespace

ControllerServiceConfig ControllerServiceConfig::from_yaml(const YAML::Node& root, const std::string& origin) {
  ControllerServiceConfig c;
  const config::ConfigSection own(root, "controller_service", origin);
  own.allow_only({"input_timeout_s", "status_period_s", "period_s", "stale_input_max_cycles"});
  ControllerServiceSettings& s = c.settings;
  s.input_timeout_s = own.number("input_timeout_s", s.input_timeout_s, 1e-4, 10.0);
  s.status_period_s = own.number("status_period_s", s.status_period_s, 1e-3, 10.0);
  s.period_s = own.number("period_s", s.period_s, 1e-5, kMaxDt_s);
  s.stale_input_max_cycles =
      static_cast<int>(own.integer("stale_input_max_cycles", s.stale_input_max_cycles, 0, 20));
  const auto section = [&](const char* name) {
    return root && root.IsMap() && root[name] ? YAML::Clone(root[name]) : YAML::Node();
  };
  try {
    c.model = model::NominalParams::from_yaml(section("model"));
    c.model.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(origin + ": " + e.what());
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(origin + ": " + e.what());
  }
  c.controllers = section("controllers");
  return c;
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
  try {
    controller_->configure(model_, config.controllers);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(std::string("controllers: ") + e.what());
  }
  // Until the first computed cycle, "the last tensions" are the pretension floor: what the bridge
  // itself holds without a controller.
  const YAML::Node allocation =
      config.controllers && config.controllers.IsMap() ? config.controllers["allocation"] : YAML::Node();
  out_.tension_N = Vec4::Constant(AllocationParams::from_yaml(allocation).pretension_N);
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

// ---- DDS service -------------------------------------------------------------------------------------

static_assert(static_cast<std::uint32_t>(UpdateStatus::kOk) == msg::UPDATE_OK &&
              static_cast<std::uint32_t>(UpdateStatus::kTensionSaturated) == msg::UPDATE_TENSION_SATURATED &&
              static_cast<std::uint32_t>(UpdateStatus::kUnreachable) == msg::UPDATE_UNREACHABLE &&
              static_cast<std::uint32_t>(UpdateStatus::kInvalidInput) == msg::UPDATE_INVALID_INPUT &&
              static_cast<std::uint32_t>(UpdateStatus::kNotActive) == msg::UPDATE_NOT_ACTIVE);

namespace {
// Lockstep waits for every input of a cycle: no stand-ins there (the runs stay deterministic).
ControllerServiceConfig for_clock(ControllerServiceConfig c, dds::ClockMode clock) {
  if (clock == dds::ClockMode::kLockstep) c.settings.stale_input_max_cycles = 0;
  return c;
}

/// The name is the controller's partition on cdcr/cable_cmd (and its identity's, secured): the bridge
/// takes no command of a partition whose name is not valid.
std::string checked_name(std::string name) {
  if (!dds::ControllerNames::is_valid_name(name))
    throw std::invalid_argument("controller name '" + name +
                                "' must be 1 to 32 letters, digits or '_-.:' (it names the controller's partition)");
  return name;
}
}  // namespace

struct ControllerService::Impl {
  static constexpr int kTip = 0, kReference = 1, kMotor = 2;
  static constexpr std::array<std::string_view, 3> kInputNames{"cdcr/tip_state", "cdcr/reference", "cdcr/motor_state"};
  using Join = dds::CycleJoin<3>;
  static constexpr std::uint32_t kSilentAfterCycles = 3;   // lockstep: CycleJoin::set_silent_after

  dds::NodeOptions options;
  ControllerServiceConfig config;
  std::string name;
  std::string algorithm;
  ControllerCycle cycle;
  dds::Participant participant;
  dds::Reader<msg::TipState> tip_reader;
  dds::Reader<msg::Reference> reference_reader;
  dds::Reader<msg::MotorState> motor_reader;
  dds::Reader<msg::ActiveController> active_reader;
  dds::RecordBatcher batcher;   // before the writer recorded into it
  dds::Writer<msg::CableCmd> cmd_writer;
  dds::Writer<msg::ControllerStatus> status_writer;
  dds::StepAcker acker;
  dds::WaitLoop loop;   // after the readers it waits on

  Join join;
  msg::TipState tip_slot{}, tip_in{};
  msg::Reference reference_slot{}, reference_in{};
  msg::MotorState motor_slot{}, motor_in{};
  msg::ActiveController active{}, active_in{};
  bool have_active = false;
  msg::CableCmd cmd{};
  msg::ControllerStatus status{};
  std::uint64_t last_status_ns = 0;
  std::uint64_t last_update_ns = 0;
  std::uint64_t late_samples_total = 0;
  std::uint64_t inputs_ahead_total = 0;
  std::uint32_t silent_logged = 0;   // join.silent() as last logged
  std::array<dds::CycleGuard, 3> guards{};
  RateLimit late_log, input_log, reject_log, dt_log, guard_log;

  Impl(const dds::NodeOptions& o, std::string n, std::string_view alg, const ControllerServiceConfig& c)
      : options(o),
        config(c),
        name(checked_name(std::move(n))),
        algorithm(alg),
        cycle(alg, dds::controller_id_of(name), for_clock(c, o.clock)),
        participant(dds::make_participant(o)),
        tip_reader(participant, dds::topics::kTipState),
        reference_reader(participant, dds::topics::kReference),
        motor_reader(participant, dds::topics::kMotorState),
        active_reader(participant, dds::topics::kActiveController),
        batcher(participant, dds::controller_id_of(name), dds::controller_partition(name)),
        cmd_writer(participant, dds::topics::kCableCmd, dds::controller_partition(name)),
        status_writer(participant, dds::topics::kControllerStatus),
        acker(participant, dds::controller_id_of(name), o.clock) {
    // tip_state(k), reference(k) and motor_state(k) are each one service away from the plant's
    // cycle k (estimator, supervisor, bridge), so any of them may come last: all are waited on.
    loop.attach(tip_reader);
    loop.attach(reference_reader);
    loop.attach(motor_reader);
    loop.attach(active_reader);
    // A dead supervisor or estimator would cost input_timeout_s a cycle for as long as it is dead.
    if (o.clock == dds::ClockMode::kLockstep) join.set_silent_after(kSilentAfterCycles);
    dds::record_into(cmd_writer, batcher);
    status.controller_id(cycle.wire_id());
    status.algorithm(cycle.algorithm());
    dds::copy_to_field(status.name(), name);
  }

  bool inputs_matched() const noexcept {
    return tip_reader.matched_writers() > 0 && reference_reader.matched_writers() > 0 &&
           motor_reader.matched_writers() > 0 && active_reader.matched_writers() > 0;
  }

  void emit() noexcept {
    const std::uint64_t k = join.cycle();
    const bool has_tip = join.has(kTip), has_ref = join.has(kReference), has_motor = join.has(kMotor);
    const std::uint64_t invalid_before = cycle.counters().invalid_inputs_total;
    const std::uint64_t dt_fallbacks_before = cycle.counters().dt_fallbacks_total;
    cycle.step(k, has_tip ? &tip_slot : nullptr, has_ref ? &reference_slot : nullptr,
               has_motor ? &motor_slot : nullptr, have_active ? &active : nullptr, cmd);
    join.clear();
    log_silent_inputs(k);
    const dds::Result r = cmd_writer.write_stamped(cmd);
    last_update_ns = cmd.header().stamp_ns();
    acker.ack(k);
    if (r != dds::Result::kOk) spdlog::warn("cycle {}: cable_cmd write failed: {}", k, dds::to_string(r));
    if (cycle.counters().dt_fallbacks_total != dt_fallbacks_before) {
      std::uint64_t suppressed = 0;
      if (dt_log.should_log(monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: motor_state t_s step outside (0, 0.1] s: used the nominal period {} s "
                     "({} more not logged, {} in total)",
                     k, config.settings.period_s, suppressed, cycle.counters().dt_fallbacks_total);
    }
    if (cycle.counters().invalid_inputs_total != invalid_before) {
      std::uint64_t suppressed = 0;
      const std::uint64_t now = monotonic_ns();
      if (!(has_tip && has_ref && has_motor)) {
        if (input_log.should_log(now, suppressed))
          spdlog::warn("cycle {}: gave up without {}{}{}: holding the last tensions ({} more not logged)", k,
                       has_tip ? "" : "tip_state ", has_ref ? "" : "reference ", has_motor ? "" : "motor_state",
                       suppressed);
      } else if (reject_log.should_log(now, suppressed)) {
        spdlog::warn("cycle {}: input rejected ({}), update status {}: holding the last tensions "
                     "({} more not logged, {} invalid inputs in total)",
                     k, cycle.last_rejection()[0] != '\0' ? cycle.last_rejection() : "controller refused it",
                     cmd.update_status(), suppressed, cycle.counters().invalid_inputs_total);
      }
    }
  }

  /// Once when an input falls silent (CycleJoin::set_silent_after) and once when it is heard again.
  void log_silent_inputs(std::uint64_t k) noexcept {
    const std::uint32_t before = silent_logged, now = join.silent();
    silent_logged = now;
    for (int i = 0; i < 3; ++i) {
      const std::uint32_t bit = 1u << i;
      if ((now & bit) != 0 && (before & bit) == 0)
        spdlog::warn("cycle {}: {} silent for {} cycles: not waited for until it is heard again", k, kInputNames[i],
                     kSilentAfterCycles);
      else if ((now & bit) == 0 && (before & bit) != 0)
        spdlog::info("cycle {}: {} heard again", k, kInputNames[i]);
    }
  }

  template <class T>
  void store(int index, std::uint64_t k, T& slot, const T& in) noexcept {
    // Each input's cycle through its own guard: a forged cycle of one source cannot stall the others.
    if (!dds::admit_logged(guards[static_cast<std::size_t>(index)], join, k, kInputNames[index], inputs_ahead_total,
                           guard_log, monotonic_ns()))
      return;
    switch (join.offer(k)) {
      case Join::Offer::kLate: {
        join.heard(index);
        ++late_samples_total;
        std::uint64_t suppressed = 0;
        if (late_log.should_log(monotonic_ns(), suppressed))
          spdlog::warn("dropped a late input of cycle {} ({} more not logged)", k, suppressed);
        return;
      }
      case Join::Offer::kGiveUpFirst:
        emit();
        break;
      case Join::Offer::kStore:
        break;
    }
    slot = in;
    join.store(index, k, monotonic_ns());
    if (join.complete()) emit();
  }

  void offer(int index) noexcept {
    switch (index) {
      case kTip: store(kTip, tip_in.header().cycle(), tip_slot, tip_in); break;
      case kReference: store(kReference, reference_in.header().cycle(), reference_slot, reference_in); break;
      default: store(kMotor, motor_in.header().cycle(), motor_slot, motor_in); break;
    }
  }

  void drain() noexcept {
    if (active_reader.take_latest(active_in) == dds::Result::kOk) {
      if (!have_active || active_in.active_id() != active.active_id() ||
          active_in.effective_cycle() != active.effective_cycle())
        spdlog::info("active controller {} (standby {}) from cycle {}{}", active_in.active_id(),
                     active_in.standby_id(), active_in.effective_cycle(),
                     active_in.active_id() == cycle.wire_id() ? ": me" : "");
      active = active_in;
      have_active = true;
    }
    for (;;) {
      std::array<bool, 3> got{tip_reader.take(tip_in) == dds::Result::kOk,
                              reference_reader.take(reference_in) == dds::Result::kOk,
                              motor_reader.take(motor_in) == dds::Result::kOk};
      if (!got[0] && !got[1] && !got[2]) return;
      const std::array<std::uint64_t, 3> k{tip_in.header().cycle(), reference_in.header().cycle(),
                                           motor_in.header().cycle()};
      // Older cycles first, so samples taken together do not make a spurious give-up.
      for (int n = 0; n < 3; ++n) {
        int best = -1;
        for (int i = 0; i < 3; ++i)
          if (got[i] && (best < 0 || k[i] < k[best])) best = i;
        if (best < 0) break;
        got[best] = false;
        offer(best);
      }
    }
  }

  void publish_status(std::uint64_t now_ns) noexcept {
    const ControllerCounters& c = cycle.counters();
    status.lifecycle(cycle.lifecycle());
    status.role(cycle.role());
    status.cycles_total(c.updates_total);
    status.saturations_total(c.saturations_total);
    status.invalid_inputs_total(c.invalid_inputs_total);
    status.input_deadline_misses_total(c.input_deadline_misses_total);
    status.stale_inputs_total(c.stale_inputs_total);
    status.last_update_ns(last_update_ns);
    status.last_cycle(c.last_cycle);
    status_writer.write_stamped(status);
    last_status_ns = now_ns;
  }

  int run() {
    const auto timeout_ns = static_cast<std::uint64_t>(config.settings.input_timeout_s * 1e9);
    const auto status_ns = static_cast<std::uint64_t>(config.settings.status_period_s * 1e9);
    spdlog::info("running: --id {} (wire id {}), algorithm {}, domain {}, clock {}", name, cycle.wire_id(),
                 algorithm, options.domain_id, dds::to_string(options.clock));
    publish_status(monotonic_ns());
    const dds::Wake end = loop.run(std::chrono::milliseconds(10), [&](dds::Wake) {
      if (acker.lockstep()) acker.poll_hello(inputs_matched());   // status calls: lockstep only
      drain();
      const std::uint64_t now = monotonic_ns();
      if (acker.lockstep() && join.timed_out(now, timeout_ns)) emit();
      if (now - last_status_ns >= status_ns) publish_status(now);
      batcher.poll(now);
      return true;
    });
    publish_status(monotonic_ns());
    const ControllerCounters& c = cycle.counters();
    spdlog::info("stopped: {} cycles, {} updates, {} saturated, {} invalid inputs ({} rejected references, "
                 "{} input deadline misses), {} inputs stood in for by an older one, {} idle, {} activations "
                 "({} handovers), {} dt fallbacks, {} late samples, {} too far ahead (dropped)",
                 c.cycles_total, c.updates_total, c.saturations_total, c.invalid_inputs_total,
                 c.rejected_references_total, c.input_deadline_misses_total, c.stale_inputs_total, c.not_active_total,
                 c.activations_total, c.handovers_total, c.dt_fallbacks_total, late_samples_total, inputs_ahead_total);
    return end == dds::Wake::kError ? cdcr::exit_code::kRuntimeError : cdcr::exit_code::kOk;
  }
};

ControllerService::ControllerService(const dds::NodeOptions& options, std::string name, std::string_view algorithm,
                                     const ControllerServiceConfig& config)
    : impl_(std::make_unique<Impl>(options, std::move(name), algorithm, config)) {}
ControllerService::~ControllerService() = default;
int ControllerService::run() { return impl_->run(); }
void ControllerService::request_stop() noexcept { impl_->loop.request_stop(); }
dds::WaitLoop& ControllerService::loop() noexcept { return impl_->loop; }
std::uint32_t ControllerService::wire_id() const noexcept { return impl_->cycle.wire_id(); }

}  // namespace cdcr::control
