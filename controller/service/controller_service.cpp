// The controller service's DDS side: readers, the cycle join, writers and the loop around
// ControllerCycle (controller_cycle.cpp).
#include "controller/service/controller_service.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include <spdlog/spdlog.h>

#include "services/controller_names.hpp"
#include "services/record_batch.hpp"

namespace cdcr::control {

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
