// MotorBridgeService: the cycle (decisions, commands, motor_raw, the failsafe's output, the loop);
// backend hardware's clock and drives are motor_bridge_hardware.cpp.
#include "motor_bridge/motor_bridge_impl.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cdcr::bridge {

static_assert(static_cast<std::uint32_t>(Mode::kFailsafePretension) == msg::BRIDGE_FAILSAFE_PRETENSION);
static_assert(static_cast<std::uint32_t>(Mode::kApplying) == msg::BRIDGE_APPLYING);
static_assert(static_cast<std::uint32_t>(Mode::kFailsafeHold) == msg::BRIDGE_FAILSAFE_HOLD);
static_assert(static_cast<std::uint32_t>(Mode::kFailsafeRamp) == msg::BRIDGE_FAILSAFE_RAMP);
static_assert(static_cast<std::uint32_t>(Mode::kEstop) == msg::BRIDGE_ESTOP);
static_assert(kUpdateOk == msg::UPDATE_OK && kUpdateTensionSaturated == msg::UPDATE_TENSION_SATURATED &&
              kUpdateUnreachable == msg::UPDATE_UNREACHABLE && kUpdateInvalidInput == msg::UPDATE_INVALID_INPUT &&
              kUpdateNotActive == msg::UPDATE_NOT_ACTIVE && kRoleActive == msg::ROLE_ACTIVE);
static_assert(kCables == static_cast<int>(msg::NUM_CABLES));

namespace {

std::string_view mode_name(Mode mode) noexcept {
  switch (mode) {
    case Mode::kFailsafePretension: return "pretension";
    case Mode::kApplying: return "applying";
    case Mode::kFailsafeHold: return "hold";
    case Mode::kFailsafeRamp: return "ramp";
    case Mode::kEstop: return "e-stop";
  }
  return "?";
}

bool all_finite(const std::array<double, 3>& v) noexcept {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

CableCommand to_command(const msg::CableCmd& s) noexcept {
  CableCommand c;
  c.controller_id = s.controller_id();
  c.cycle = s.header().cycle();
  c.update_status = s.update_status();
  c.role = s.role();
  c.origin_stamp_ns = s.header().origin_stamp_ns();
  for (int i = 0; i < kCables; ++i) c.tension_N[i] = s.tension_N()[i];
  for (int i = 0; i < 3; ++i) c.task_force_N[i] = s.task_force_N()[i];
  c.other_fields_finite = all_finite(s.nn_estimate_N()) && all_finite(s.sliding_surface_cmps());
  return c;
}

}  // namespace

/// How far a cable_cmd's cycle may be ahead of the newest motor_raw (0.1 s at 1 kHz).
constexpr std::uint64_t kMaxCommandLeadCycles = 100;

/// Lockstep: a cycle's command is the command of that cycle, never an older one (determinism).
BridgeParams params_for(BridgeParams params, dds::ClockMode clock) {
  if (clock == dds::ClockMode::kLockstep) params.command_max_age_cycles = 0;
  return params;
}

/// The hardware backend runs on the wall clock: it numbers the cycles itself.
const BridgeConfig& checked(const BridgeConfig& cfg, dds::ClockMode clock) {
  if (cfg.backend == "hardware" && clock == dds::ClockMode::kLockstep)
    throw std::invalid_argument("motor_bridge.backend = hardware needs --clock wall (the drives do not wait for a "
                                "simulation step), got --clock lockstep");
  return cfg;
}

MotorBridgeService::Impl::Impl(const dds::NodeOptions& options, const BridgeConfig& cfg)
    : config(checked(cfg, options.clock)),
      lockstep(options.clock == dds::ClockMode::kLockstep),
      hardware(cfg.backend == "hardware"),
      participant(dds::make_participant(options)),
      command_writers(participant),
      cable_cmd(participant, dds::topics::kCableCmd, dds::qos::kCableCmdReader),
      active(participant, dds::topics::kActiveController),
      batcher(participant, msg::SERVICE_ID_MOTOR_BRIDGE),
      torque_writer(participant, dds::topics::kMotorTorqueCmd),
      state_writer(participant, dds::topics::kMotorState),
      acker(participant, msg::SERVICE_ID_MOTOR_BRIDGE, options.clock),
      logic(params_for(cfg.logic, options.clock)) {
  dds::record_into(torque_writer, batcher);
  dds::record_into(state_writer, batcher);
  if (hardware) {
    // Before the drives are enabled: a DDS failure must not leave them powered.
    motor_raw_writer.emplace(participant, dds::topics::kMotorRaw);
    drives = std::make_unique<innfos::MotorGroup>(innfos::open_transport(cfg.hardware), cfg.hardware);
    arm_drives();
    spdlog::info("hardware: 4 drives enabled in current mode over {}, cycle {} s, CAN bus load ~{:.2f}",
                 drives->transport().describe(), cfg.period_s, cfg.can_bus_load());
  } else {
    motor_raw.emplace(participant, dds::topics::kMotorRaw);
    loop.attach(*motor_raw);
  }
  loop.attach(cable_cmd);
  loop.attach(active);
}

void MotorBridgeService::Impl::take_decisions() noexcept {
  while (active.take(active_sample) == dds::Result::kOk) {
    Decision d;
    d.active_id = active_sample.active_id();
    d.standby_id = active_sample.standby_id();
    d.effective_cycle = active_sample.effective_cycle();
    d.estop = (active_sample.flags() & msg::ACTIVE_ESTOP) != 0;
    logic.set_decision(d);
    names.learn(d.active_id, active_sample.active_name());
    names.learn(d.standby_id, active_sample.standby_name());
    spdlog::info("active_controller: active {} standby {} from cycle {}{}", names.label(d.active_id).view(),
                 names.label(d.standby_id).view(), d.effective_cycle, d.estop ? " E-STOP" : "");
  }
}

void MotorBridgeService::Impl::take_commands(std::uint64_t now_ns) noexcept {
  while (cable_cmd.take(cmd_sample, cmd_writer) == dds::Result::kOk) {
    const CableCommand c = to_command(cmd_sample);
    // A command speaks for the controller its writer's partition names, and for no other: under
    // the secure profile that partition is the writer's identity's alone (docs/security.md).
    if (const std::uint32_t writer_id = command_writers.id_of(cmd_writer); writer_id == 0 || writer_id != c.controller_id) {
      ++commands_unbound_total;
      if (unbound_log.allow(c.controller_id, now_ns))
        spdlog::warn("cable_cmd under controller {}'s id refused: its writer's partition names {} (a controller "
                     "speaking for another, forged, or not discovered yet; {} refused so far)",
                     names.label(c.controller_id).view(), writer_id == 0 ? "no controller" : names.label(writer_id).view(),
                     commands_unbound_total);
      continue;
    }
    // A command answers a cycle this bridge has seen, or one a little ahead (wall clock: a controller
    // gives up on a late motor_state and computes the newer cycle of its other inputs). One far ahead
    // is from before a restart (the drives count from 1 again; durable writers replay their last
    // sample to a new reader) or forged: kept, it would displace every real command of its
    // controller until the cycles caught up with it.
    if (c.cycle > last_raw_cycle + kMaxCommandLeadCycles) {
      ++commands_ahead_total;
      if (rejected_log.allow(c.controller_id, now_ns))
        spdlog::warn("cable_cmd of controller {} for cycle {} ignored: the newest cycle is {} (a command from before "
                     "a restart, or forged; {} so far)",
                     names.label(c.controller_id).view(), c.cycle, last_raw_cycle, commands_ahead_total);
      continue;
    }
    const Offer result = logic.offer(c);
    if (result == Offer::kStored || result == Offer::kStale) {   // a controller that commands the loop
      timeouts_in_a_row = 0;
      if (commands_silent) {
        commands_silent = false;
        spdlog::info("cable_cmd heard again (controller {}, cycle {}): cycles wait for the command again",
                     names.label(c.controller_id).view(), c.cycle);
      }
    }
    if (result == Offer::kDropped && rejected_log.allow(c.controller_id, now_ns))
      spdlog::warn("cable_cmd of controller {} cycle {} dropped: every slot holds a command of a nearer cycle (a "
                   "flood of commands ahead; {} dropped so far)",
                   names.label(c.controller_id).view(), c.cycle, logic.counters().commands_dropped_full_total);
    if (result == Offer::kRejected && rejected_log.allow(c.controller_id, now_ns)) {
      spdlog::warn("cable_cmd of controller {} cycle {} refused: tensions [{}, {}, {}, {}] N must be finite and "
                   "within [0, {}] N, every other value finite ({} refused so far)",
                   names.label(c.controller_id).view(), c.cycle, c.tension_N[0], c.tension_N[1], c.tension_N[2], c.tension_N[3],
                   config.logic.max_tension_N, logic.counters().commands_rejected_total);
    }
  }
  const dds::LivelinessCounts live = cable_cmd.liveliness();
  if (live.losses_total > liveliness_losses_seen) {
    liveliness_losses_seen = live.losses_total;
    logic.note_liveliness_lost();
    spdlog::warn("a cable_cmd writer lost liveliness ({} alive, {} not alive)", live.alive, live.not_alive);
  }
}

void MotorBridgeService::Impl::finish_cycle(std::uint64_t now_ns, bool gave_up) noexcept {
  const CycleOutput& out = logic.complete(open_cycle, open_t_s);
  cycle_open = false;
  torque_sample.header().cycle(out.cycle);
  torque_sample.header().origin_stamp_ns(out.origin_stamp_ns != 0 ? out.origin_stamp_ns : open_raw_stamp_ns);
  for (int i = 0; i < kCables; ++i) torque_sample.torque_Nm()[i] = out.torque_Nm[i];
  torque_sample.source_controller_id(out.source_controller_id);
  torque_sample.bridge_mode(static_cast<std::uint32_t>(out.mode));
  if (hardware) apply_to_drives(out, now_ns);
  const dds::Result written = torque_writer.write_stamped(torque_sample);
  acker.ack(out.cycle);

  if (written != dds::Result::kOk)
    spdlog::error("cycle {}: motor_torque_cmd write failed: {}", out.cycle, dds::to_string(written));
  if (gave_up) {
    ++give_ups_total;
    if (out.mode != Mode::kEstop && out.applied_controller_id != 0 && give_up_log.allow(now_ns))
      spdlog::warn("cycle {}: gave up waiting for controller {}'s cable_cmd ({}), torque from mode {} "
                   "({} give-ups, {} hidden messages)",
                   out.cycle, names.label(out.applied_controller_id).view(), lockstep ? "input timeout or newer cycle" : "newer cycle",
                   mode_name(out.mode), give_ups_total, give_up_log.suppressed_total());
  }
  if (out.clamped_mask != 0 && clamp_log.allow(now_ns))
    spdlog::warn("cycle {}: torque clamped at {} N m (mask 0x{:x}, {} clamps)", out.cycle,
                 config.logic.torque_limit_Nm, out.clamped_mask, logic.counters().torque_clamps_total);
  if (out.fell_back)
    spdlog::warn("cycle {}: fallback to standby controller {} (fallback {})", out.cycle, names.label(out.applied_controller_id).view(),
                 logic.counters().fallbacks_total);
  if (out.switched)
    spdlog::info("cycle {}: switched to controller {} (switch {})", out.cycle, names.label(out.applied_controller_id).view(),
                 logic.counters().switches_total);
  if (out.mode != last_mode || out.applied_controller_id != last_applied_id) {
    if (mode_log.allow(now_ns) || out.mode == Mode::kEstop)
      spdlog::info("cycle {}: mode {} -> {}, applied controller {}", out.cycle, mode_name(last_mode),
                   mode_name(out.mode), names.label(out.applied_controller_id).view());
    last_mode = out.mode;
    last_applied_id = out.applied_controller_id;
  }
}

void MotorBridgeService::Impl::start_over(const char* why, std::uint64_t cycle) noexcept {
  ++plant_restarts_total;
  spdlog::warn("motor_raw: {} {}: the plant restarted, the bridge starts over ({} restarts)", why, cycle,
               plant_restarts_total);
  cycle_open = false;
  last_raw_cycle = 0;
  logic.restart();
}

void MotorBridgeService::Impl::on_motor_raw(const msg::MotorRaw& raw, std::uint64_t now_ns) noexcept {
  const std::uint64_t k = raw.header().cycle();
  // The cycle rule (services/cycle_guard.hpp): a jump beyond the lead is forged or stale, unless a
  // run of consecutive cycles confirms it; cycle 1 is a restarted plant.
  const dds::CycleGuard::Verdict verdict = raw_guard.check(k);
  if (verdict == dds::CycleGuard::Verdict::kResync && k == 1 && last_raw_cycle >= 1) {
    // Without this the bridge ignored the new plant until its cycles passed the old count (7 s after
    // a restart at cycle 7 000). A forged cycle 1 costs the open cycle: the real next one is within
    // the guard's lead of the cycle before it.
    start_over("cycle 1 after cycle", last_raw_cycle);
  }
  // The bridge's decisions only go forward: an older cycle (a replay, a late sample) is ignored.
  if (k <= last_raw_cycle) {
    ++raw_out_of_order_total;
    if (gap_log.allow(now_ns))
      spdlog::warn("motor_raw cycle {} after cycle {}: ignored ({} so far)", k, last_raw_cycle, raw_out_of_order_total);
    return;
  }
  if (verdict == dds::CycleGuard::Verdict::kAhead) {
    if (gap_log.allow(now_ns))
      spdlog::warn("motor_raw cycle {} ignored: more than {} cycles ahead of cycle {} (forged or stale; {} so far)", k,
                   dds::CycleGuard::kMaxLeadCycles, last_raw_cycle, raw_guard.ahead_total());
    return;
  }
  if (last_raw_cycle != 0 && k > last_raw_cycle + 1) {
    raw_gaps_total += k - last_raw_cycle - 1;
    if (gap_log.allow(now_ns))
      spdlog::warn("motor_raw jumped from cycle {} to {} ({} cycles missed so far)", last_raw_cycle, k, raw_gaps_total);
  }
  last_raw_cycle = k;
  // The input rule: a newer cycle is the give-up trigger of the open one.
  if (cycle_open) finish_cycle(now_ns, true);

  // motor_state(k): the drives now, and what was applied in cycle k - 1.
  const CycleOutput& last = logic.last();
  const BridgeCounters& n = logic.counters();
  msg::MotorState& s = state_sample;
  s.header().cycle(k);
  s.header().origin_stamp_ns(raw.header().stamp_ns());
  s.t_s(raw.t_s());
  std::uint32_t faults = raw.drive_fault_flags();
  const bool timeout = last.mode == Mode::kFailsafeHold || last.mode == Mode::kFailsafeRamp;
  for (int i = 0; i < kCables; ++i) {
    s.angle_rad()[i] = raw.angle_rad()[i];
    s.speed_radps()[i] = raw.speed_radps()[i];
    s.torque_Nm()[i] = raw.torque_Nm()[i];
    // The same conversion as TipEkf::correct_encoders: angle zero = rest length, positive winds in.
    s.cable_length_m()[i] = config.model.rest_length_m - config.logic.spool_radius_m * raw.angle_rad()[i];
    s.applied_tension_N()[i] = last.tension_N[i];
    if ((last.clamped_mask & (1u << i)) != 0) faults |= msg::MOTOR_TORQUE_LIMIT << (8 * i);
    if ((last.limited_mask & (1u << i)) != 0) faults |= msg::MOTOR_TENSION_LIMIT << (8 * i);
    if (timeout) faults |= msg::MOTOR_CMD_TIMEOUT << (8 * i);
  }
  for (int i = 0; i < 3; ++i) s.applied_task_force_N()[i] = last.task_force_N[i];
  s.fault_flags(faults);
  s.applied_controller_id(last.applied_controller_id);
  s.applied_cycle(last.applied_cycle);
  s.bridge_mode(static_cast<std::uint32_t>(last.mode));
  s.estop_cycles_total(n.estop_cycles_total);
  s.commands_applied_total(n.commands_applied_total);
  s.commands_rejected_total(n.commands_rejected_total + commands_unbound_total);
  s.commands_ignored_total(n.commands_ignored_total);
  s.cycles_without_command_total(n.cycles_without_command_total);
  s.commands_missing_total(n.commands_missing_total);
  s.fallbacks_total(n.fallbacks_total);
  s.switches_total(n.switches_total);
  s.late_handovers_total(n.late_handovers_total);
  s.torque_clamps_total(n.torque_clamps_total);
  const dds::Result written = state_writer.write_stamped(s);
  if (written != dds::Result::kOk)
    spdlog::error("cycle {}: motor_state write failed: {}", k, dds::to_string(written));

  // The drives of cycle k, for the failsafe's hold of the pose when cycle k is decided. A drive in
  // fault or with a stale encoder keeps its last reading: then no spring at all (NaN), the tensions alone.
  Cable4 angle_rad{}, speed_radps{};
  constexpr std::uint32_t kUnreliable = msg::MOTOR_DRIVE_FAULT | msg::MOTOR_ENCODER_STALE;
  for (int i = 0; i < kCables; ++i) {
    const bool reliable = ((raw.drive_fault_flags() >> (8 * i)) & kUnreliable) == 0;
    angle_rad[i] = reliable ? raw.angle_rad()[i] : std::numeric_limits<double>::quiet_NaN();
    speed_radps[i] = raw.speed_radps()[i];
  }
  logic.set_motor_feedback(angle_rad, speed_radps);
  cycle_open = true;
  open_cycle = k;
  open_t_s = raw.t_s();
  open_raw_stamp_ns = raw.header().stamp_ns();
  opened_ns = now_ns;
}

void MotorBridgeService::Impl::log_status(std::uint64_t now_ns) noexcept {
  if (!status_log.allow(now_ns)) return;
  const BridgeCounters& n = logic.counters();
  const CycleOutput& o = logic.last();
  spdlog::info("cycle {} mode {} applied {}: applied {} rejected {} unbound {} ignored {} without {} fallbacks {} switches {} "
               "clamps {} step-clamps {} spread-clamps {} late-handovers {} stale {} ahead {} dropped {} give-ups {} motor_raw gaps {} out-of-order {} "
               "plant restarts {}",
               o.cycle, mode_name(o.mode), names.label(o.applied_controller_id).view(), n.commands_applied_total,
               n.commands_rejected_total, commands_unbound_total, n.commands_ignored_total, n.cycles_without_command_total, n.fallbacks_total,
               n.switches_total, n.torque_clamps_total, n.tension_step_clamps_total, n.tension_spread_clamps_total, n.late_handovers_total, n.stale_commands_total,
               commands_ahead_total, n.commands_dropped_full_total, give_ups_total, raw_gaps_total, raw_out_of_order_total,
               plant_restarts_total);
  if (hardware) {
    const innfos::MotorGroup::Counters& d = drives->counters();
    spdlog::info("drives {}: replies {} bad {} send errors {} position timeouts {} current clamps {} rejected "
                 "setpoints {} heartbeat losses {} alarms {}; cycle overruns {}, re-enable failures {}",
                 drives->enabled() ? "enabled" : "DISABLED", d.replies, d.bad_replies, d.send_errors, d.timeouts,
                 d.clamps, d.rejected_setpoints, d.heartbeat_losses, d.alarms, hw_overruns_total,
                 hw_reenable_failures_total);
  }
}

int MotorBridgeService::Impl::run() {
  using std::chrono::nanoseconds;
  const auto input_timeout_ns = static_cast<std::uint64_t>(config.input_timeout_s * 1e9);
  spdlog::info("motor bridge: {} clock, backend {}, domain {}, torque = tension * {} m / {} (limit {} N m), "
               "pretension {} N, fallback after {} cycles, failsafe hold {} s ramp {} s",
               lockstep ? "lockstep" : "wall", config.backend, participant.domain_id(), config.logic.spool_radius_m,
               config.logic.motor_efficiency, config.logic.torque_limit_Nm, config.logic.pretension_N,
               config.logic.fallback_after_cycles, config.logic.failsafe_hold_s, config.logic.failsafe_ramp_s);
  if (hardware) hw_start_ns = hw_next_tick_ns = monotonic_ns();
  for (;;) {
    nanoseconds timeout{100'000'000};
    if (hardware) {
      const std::uint64_t now = monotonic_ns();
      timeout = nanoseconds(hw_next_tick_ns > now ? hw_next_tick_ns - now : 0);
    }
    if (lockstep && cycle_open) {
      const std::uint64_t now = monotonic_ns();
      const std::uint64_t due = opened_ns + input_timeout_ns;
      timeout = nanoseconds(due > now ? due - now : 0);
    }
    if (lockstep) timeout = std::min(timeout, nanoseconds(50'000'000));   // hello every 200 ms
    const dds::Wake wake = loop.wait(timeout);
    if (wake == dds::Wake::kStop) break;
    if (wake == dds::Wake::kError) {
      spdlog::error("the wait set failed");
      return cdcr::exit_code::kRuntimeError;
    }
    const std::uint64_t now = monotonic_ns();
    if (!hardware && lockstep)   // status calls: lockstep only
      acker.poll_hello(motor_raw->matched_writers() > 0 && cable_cmd.matched_writers() > 0 &&
                       active.matched_writers() > 0);
    take_decisions();
    take_commands(now);
    if (hardware) {
      if (now >= hw_next_tick_ns) {
        hardware_tick(now);
        take_commands(now);
      }
    } else {
      while (motor_raw->take(raw_sample) == dds::Result::kOk) {
        // A new writer (after the old one's silence, endpoint.hpp): a restarted plant, whatever its
        // first cycle heard, so it is not taken for old.
        if (motor_raw->writer_changes_total() != raw_writer_changes) {
          raw_writer_changes = motor_raw->writer_changes_total();
          raw_guard.restart();
          start_over("a new writer of rig/motor_raw at cycle", raw_sample.header().cycle());
        }
        on_motor_raw(raw_sample, now);
        // Commands of the new cycle may already be queued behind it.
        take_commands(now);
      }
    }
    if (cycle_open && logic.ready(open_cycle)) {
      finish_cycle(now, false);
      timeouts_in_a_row = 0;
    }
    if (cycle_open && lockstep && (commands_silent || now - opened_ns >= input_timeout_ns)) {
      finish_cycle(now, true);
      if (!commands_silent && ++timeouts_in_a_row >= kSilentAfterTimeouts) {
        commands_silent = true;
        spdlog::warn("no cable_cmd in time for {} cycles in a row: the controllers are silent; cycles no longer "
                     "wait {} s for one until a command is heard again",
                     kSilentAfterTimeouts, config.input_timeout_s);
      }
    }
    batcher.poll(now);
    log_status(now);
  }
  if (hardware) {
    drives->disable_all();
    spdlog::info("hardware: drives disabled");
  }
  spdlog::info("motor bridge stopped at cycle {}", logic.last_decided_cycle());
  return cdcr::exit_code::kOk;
}

MotorBridgeService::MotorBridgeService(const dds::NodeOptions& options, const BridgeConfig& config)
    : impl_(std::make_unique<Impl>(options, config)) {}
MotorBridgeService::~MotorBridgeService() = default;
int MotorBridgeService::run() { return impl_->run(); }
void MotorBridgeService::request_stop() noexcept { impl_->loop.request_stop(); }

}  // namespace cdcr::bridge
