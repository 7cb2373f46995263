// SupervisorCore: each cycle of the plant, the bridge's state (decisions adopted, fallbacks, switches,
// failsafe, starvation, faults) and the reference it produces.
#include "supervisor/service/supervisor_core.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "services/controller_names.hpp"
#include "services/node.hpp"
#include "supervisor/service/supervisor_core_detail.hpp"

namespace cdcr::supervisor {
using namespace detail;

// ---- cycles -------------------------------------------------------------------------------------------

bool SupervisorCore::trajectory_active() const noexcept {
  return (state_ == msg::SYSTEM_RUNNING || state_ == msg::SYSTEM_HOLD) && reference_id_ != 0;
}

bool SupervisorCore::on_motor_state(const msg::MotorState& sample, std::uint64_t now_ns, msg::Reference& out) noexcept {
  if (!begin_cycle(sample.header().cycle(), sample.t_s())) return false;
  on_bridge_state(sample, now_ns);
  fill_reference(sample.header().cycle(), sample.header().origin_stamp_ns(), sample.t_s(), out);
  return true;
}

bool SupervisorCore::on_plant_cycle(std::uint64_t cycle, double t_s, std::uint64_t origin_stamp_ns,
                                    msg::Reference& out) noexcept {
  if (!begin_cycle(cycle, t_s)) return false;
  fill_reference(cycle, origin_stamp_ns, t_s, out);
  return true;
}

void SupervisorCore::plant_restarted(const std::string& how) noexcept {
  spdlog::warn("the plant restarted: {}", how);
  if (trajectory_active() || pending_run_.active) enter_fault(fmt::format("the plant restarted ({}) during a run", how));
  have_cycle_ = false;
  period_s_ = 0.0;
}

void SupervisorCore::on_plant_writer_changed() noexcept {
  plant_cycle_guard_.restart();
  if (have_cycle_) plant_restarted(fmt::format("a new writer of rig/motor_raw after cycle {}", cycle_));
}

bool SupervisorCore::begin_cycle(std::uint64_t k, double t_s) noexcept {
  // The plant time drives the trajectory: checked before the cycle rule sees the cycle, so a sample
  // refused for its time does not move the newest trusted cycle either.
  const char* refused = nullptr;
  if (!std::isfinite(t_s)) {
    refused = "its plant time is not finite";
  } else if (have_cycle_ && k > cycle_ && k != 1) {
    const double lead_s = static_cast<double>(k - cycle_) * std::max(period_s_, 0.0) + kMaxPlantTimeLead_s;
    const bool follows = t_s >= cycle_t_s_ && t_s <= cycle_t_s_ + lead_s;
    // A real jump of the plant's clock (a long overrun on the rig) shows as a run of such cycles: the
    // kResyncRun-th in a row is taken, as the cycle rule does.
    time_refusals_in_a_row_ = follows ? 0 : time_refusals_in_a_row_ + 1;
    if (!follows && time_refusals_in_a_row_ < dds::CycleGuard::kResyncRun)
      refused = "its plant time does not follow the cycles";
    if (!follows && refused == nullptr) {
      time_refusals_in_a_row_ = 0;
      spdlog::warn("plant cycle {} at t = {} s: {} cycles in a row had a plant time off the cycles, taken now", k,
                   t_s, dds::CycleGuard::kResyncRun);
    }
  }
  if (refused == nullptr) {
    const dds::CycleGuard::Verdict verdict = plant_cycle_guard_.check(k);
    if (!dds::CycleGuard::trusted(verdict))
      refused = verdict == dds::CycleGuard::Verdict::kOld ? "it is not newer than the current cycle"
                                                          : "it is more than the allowed lead ahead";
  }
  if (refused != nullptr) {
    ++plant_cycles_refused_total_;
    if (plant_cycles_refused_total_ % 1000 == 1)   // the first and every 1000th
      spdlog::warn("plant cycle {} at t = {} s refused: {} (cycle {} at t = {} s; {} refused so far)", k, t_s, refused,
                   cycle_, cycle_t_s_, plant_cycles_refused_total_);
    return false;
  }
  if (k == 1 && have_cycle_ && cycle_ > 1) plant_restarted(fmt::format("cycle 1 after cycle {}", cycle_));
  if (pending_run_.active && k >= pending_run_.start_cycle) start_pending_run(k);
  if (have_cycle_ && k == cycle_ + 1 && t_s > cycle_t_s_) period_s_ = t_s - cycle_t_s_;
  cycle_ = k;
  cycle_t_s_ = t_s;
  have_cycle_ = true;
  return true;
}

void SupervisorCore::on_bridge_state(const msg::MotorState& sample, std::uint64_t now_ns) noexcept {
  const std::uint64_t k = sample.header().cycle();
  const bool first = !have_bridge_state_;
  have_bridge_state_ = true;
  bridge_.seen = true;
  bridge_.last_seen_ns = now_ns;
  last_motor_ns_ = now_ns;
  bridge_commands_rejected_total_ = sample.commands_rejected_total();

  if (first) {
    bridge_fallbacks_seen_ = sample.fallbacks_total();
    last_applied_id_ = sample.applied_controller_id();
    bridge_first_seen_ns_ = now_ns;
    adopt_bridge_decision(sample);
  } else {
    check_fallback(sample, now_ns);
  }
  if (pending_.active && !pending_.published &&
      (sample.applied_controller_id() == active_id_ || k + settings_.switch_lead_cycles >= pending_.effective_cycle)) {
    pending_.published = true;
    if (sample.applied_controller_id() != active_id_)
      spdlog::warn("switch to {} at cycle {}: the bridge does not apply {} yet {} cycles before it; deciding now",
                   display_name(pending_.target_id), pending_.effective_cycle, display_name(active_id_),
                   pending_.effective_cycle - k);
    set_decision(pending_.target_id, pending_.standby_id, pending_.effective_cycle);
    spdlog::info("switch to {} at cycle {} published at cycle {}", display_name(pending_.target_id),
                 pending_.effective_cycle, k);
  }
  check_drive_faults(sample);
  check_pinned(sample, now_ns);
  check_switch(sample);
  check_failsafe(sample);
  check_starvation(sample);
  check_unordered_estop(sample);
}

void SupervisorCore::adopt_bridge_decision(const msg::MotorState& sample) noexcept {
  // The bridge keeps the last decision it received. Applying a controller, or in an e-stop, before
  // this supervisor said anything, it obeys a supervisor before this one (killed and restarted, say,
  // after a switch or a fallback). That decision is kept: the configured defaults would switch the
  // robot unplanned, and an e-stop must outlive the process that ordered it.
  const std::uint32_t applied = sample.applied_controller_id();
  // Without names, update_health prefers the applied controller to the first seen. With them, the
  // pair bounds what a forged first motor_state can choose: one of the two configured.
  if (applied != 0 && applied != active_id_ && !auto_assign_) {
    if (applied == standby_id_) {
      spdlog::warn("the motor bridge applies {} already (a supervisor before this one decided it): kept active",
                   display_name(applied));
      set_decision(applied, active_id_, 0);
      set_event(fmt::format("{} kept active: the motor bridge applied it when this supervisor started",
                            display_name(applied)));
    } else {
      spdlog::warn("the motor bridge applies controller {}, which is neither of this supervisor's: not kept",
                   display_name(applied));
    }
  }
  if (sample.bridge_mode() == msg::BRIDGE_ESTOP) {
    enter_estop();
    set_event(fmt::format("e-stop kept: the motor bridge was in one when this supervisor started (cycle {}); reset "
                          "leaves it", sample.header().cycle()));
    spdlog::warn("the motor bridge is in an e-stop ordered before this supervisor started: kept until reset");
  }
}

void SupervisorCore::check_unordered_estop(const msg::MotorState& sample) noexcept {
  // An episode: from the first e-stop this supervisor did not order until 1 s without one. Its first
  // e-stop may be the bridge still holding one after a reset: the decision is said again (the bridge
  // keeps the newest). A second one after the bridge had left it, or one that lasts
  // fault_failsafe_s, is another writer of cdcr/active_controller: FAULT.
  constexpr double kEpisodeQuiet_s = 1.0;
  const bool estop = sample.bridge_mode() == msg::BRIDGE_ESTOP;
  if (state_ == msg::SYSTEM_FAULT || state_ == msg::SYSTEM_ESTOP) {
    unordered_estop_ = false;
    return;
  }
  if (!estop) {
    if (unordered_estop_) {
      estop_left_in_episode_ = true;
      if (sample.t_s() - last_unordered_estop_t_s_ >= kEpisodeQuiet_s) unordered_estop_ = false;
    }
    return;
  }
  last_unordered_estop_t_s_ = sample.t_s();
  if (!unordered_estop_) {
    unordered_estop_ = true;
    estop_left_in_episode_ = false;
    unordered_estop_since_t_s_ = sample.t_s();
    decision_dirty_ = true;
    // Right after this supervisor's own reset it is the bridge catching up: no warning for that.
    const bool after_reset = estop_released_t_s_ >= 0.0 && sample.t_s() - estop_released_t_s_ < kEpisodeQuiet_s;
    spdlog::log(after_reset ? spdlog::level::debug : spdlog::level::warn,
                "the motor bridge reports an e-stop at cycle {} that this supervisor did not order: re-publishing "
                "its decision",
                sample.header().cycle());
    return;
  }
  if (estop_left_in_episode_) {
    enter_fault(fmt::format("another writer of cdcr/active_controller: an e-stop not ordered here, again after {:.3f} s",
                            sample.t_s() - unordered_estop_since_t_s_));
    return;
  }
  if (sample.t_s() - unordered_estop_since_t_s_ >= settings_.fault_failsafe_s - 1e-9)
    enter_fault(fmt::format("another writer of cdcr/active_controller: the bridge in an e-stop not ordered here for "
                            "{:.2f} s",
                            sample.t_s() - unordered_estop_since_t_s_));
}

void SupervisorCore::check_pinned(const msg::MotorState& sample, std::uint64_t now_ns) noexcept {
  // Pinned at its limit (issue 14: with a huge gain the tension sat at the limit, the tip 18 cm off,
  // and health said "ok"): the bridge limited the applied controller's command (torque limit, tension
  // step or spread) in more than half of a window's cycles. A cable at its floor is normal, not this.
  constexpr std::uint32_t kLimitBits = msg::MOTOR_TORQUE_LIMIT | msg::MOTOR_TENSION_LIMIT;
  bool limited = false;
  for (std::uint32_t c = 0; c < msg::NUM_CABLES; ++c)
    limited = limited || ((sample.fault_flags() >> (8 * c)) & kLimitBits) != 0;
  const std::uint32_t applied =
      sample.bridge_mode() == msg::BRIDGE_APPLYING ? sample.applied_controller_id() : 0;
  if (applied != pinned_window_id_ || pinned_window_start_ns_ == 0) {
    const ControllerEntry* before = find_controller(pinned_window_id_);
    if (before != nullptr && before->pinned)
      spdlog::info("controller {} no longer pinned at its limit: no longer applied", display_name(pinned_window_id_));
    set_pinned(pinned_window_id_, false);
    pinned_window_id_ = applied;
    pinned_window_start_ns_ = now_ns;
    pinned_window_cycles_ = pinned_window_limited_ = 0;
  }
  ++pinned_window_cycles_;
  if (limited) ++pinned_window_limited_;
  if (seconds_between(pinned_window_start_ns_, now_ns) < settings_.deadline_window_s) return;
  if (applied != 0) {
    const bool pinned = 2 * pinned_window_limited_ > pinned_window_cycles_;
    const ControllerEntry* c = find_controller(applied);
    if (c != nullptr && pinned && !c->pinned)
      spdlog::warn("controller {} pinned at its limit: the bridge limited {} of its last {} commands",
                   display_name(applied), pinned_window_limited_, pinned_window_cycles_);
    else if (c != nullptr && !pinned && c->pinned)
      spdlog::info("controller {} no longer pinned at its limit", display_name(applied));
    set_pinned(applied, pinned);
  }
  pinned_window_start_ns_ = now_ns;
  pinned_window_cycles_ = pinned_window_limited_ = 0;
}

void SupervisorCore::set_pinned(std::uint32_t id, bool pinned) noexcept {
  for (ControllerEntry& c : controllers_)
    if (c.id != 0 && c.id == id) c.pinned = pinned;
}

void SupervisorCore::check_drive_faults(const msg::MotorState& sample) noexcept {
  if (state_ == msg::SYSTEM_FAULT || state_ == msg::SYSTEM_ESTOP) return;
  std::array<char, 2 * msg::NUM_CABLES> cables{};
  std::size_t n = 0;
  for (std::uint32_t c = 0; c < msg::NUM_CABLES; ++c)
    if (((sample.fault_flags() >> (8 * c)) & (msg::MOTOR_DRIVE_FAULT | msg::MOTOR_ENCODER_STALE)) != 0) {
      if (n > 0) cables[n++] = ',';
      cables[n++] = static_cast<char>('0' + c);
    }
  if (n == 0) return;
  enter_fault(fmt::format("drive fault (alarm, lost heartbeat or stale encoder) on cable {}",
                          std::string_view(cables.data(), n)));
}

void SupervisorCore::check_fallback(const msg::MotorState& sample, std::uint64_t now_ns) noexcept {
  const std::uint32_t applied = sample.applied_controller_id();
  const std::uint64_t fallbacks = sample.fallbacks_total();
  bool event = fallbacks > bridge_fallbacks_seen_;
  // Also without the counter (a bridge that does not count): the applied id moved from the active
  // controller to the standby without a switch.
  if (!event && applied != last_applied_id_ && last_applied_id_ == active_id_ && applied == standby_id_ &&
      applied != 0 && active_id_ != standby_id_)
    event = true;
  bridge_fallbacks_seen_ = fallbacks;   // also when it dropped: the bridge restarted
  const std::uint32_t previous_applied = last_applied_id_;
  last_applied_id_ = applied;
  if (!event) return;
  const std::uint32_t to = applied != 0 ? applied : standby_id_;
  // From the decision's active controller, unless a switch already named the one fallen back to:
  // then from the one the bridge applied before (0: not known).
  const std::uint32_t from = active_id_ != 0 && active_id_ != to ? active_id_
                             : previous_applied != to            ? previous_applied
                                                                 : 0u;
  record_fallback(from, to, now_ns);
}

void SupervisorCore::record_fallback(std::uint32_t from_id, std::uint32_t to_id, std::uint64_t now_ns) noexcept {
  ++fallbacks_total_;
  const std::string from = from_id != 0 && from_id != to_id ? fmt::format("from {} ", display_name(from_id)) : "";
  set_event(fmt::format("fallback {}to {} at cycle {}", from, display_name(to_id), cycle_));
  spdlog::warn("the motor bridge fell back {}to {} at cycle {} (fallback {}): the controller it applied was late or "
               "silent", from, display_name(to_id), cycle_, fallbacks_total_);
  if (pending_.active && pending_.target_id != to_id) fail_pending_switch("the bridge fell back to the standby");
  else if (pending_.active)   // the switch's target, but by the bridge's fallback: say so, count no switch
    reply_pending_switch(msg::RESULT_OK,
                         fmt::format("{} active from cycle {} by a fallback, not by the switch: the bridge fell back "
                                     "{}to it before the switch's effective cycle {}",
                                     display_name(to_id), cycle_, from, pending_.effective_cycle));
  if (to_id == 0 || to_id == active_id_) return;
  // Standby: another live controller, else the one that fell silent if its status is still fresh
  // (a wall-clock hiccup, not a death: the bridge only falls back to a standby whose command of the
  // cycle is there, and the upkeep in update_health drops it once it is LOST).
  std::uint32_t standby = pick_standby(to_id, from_id, now_ns);
  if (standby == 0) standby = pick_standby(to_id, 0, now_ns);
  set_decision(to_id, standby, cycle_);
  if (standby == 0) spdlog::warn("no live controller left as standby after the fallback to {}", display_name(to_id));
}

void SupervisorCore::check_switch(const msg::MotorState& sample) noexcept {
  if (!pending_.active) return;
  const std::uint64_t k = sample.header().cycle();
  const std::uint32_t mode = sample.bridge_mode();
  const bool applied = sample.applied_controller_id() == pending_.target_id;
  // A bridge that applies no controller (idle at pretension, e-stop) has nothing to hand over: the
  // decision is in effect from the effective cycle on.
  const bool nothing_applied = k >= pending_.effective_cycle &&
                               (mode == msg::BRIDGE_FAILSAFE_PRETENSION || mode == msg::BRIDGE_ESTOP) &&
                               sample.applied_controller_id() == 0;
  if (applied || nothing_applied) {
    ++switches_total_;
    const std::string name = display_name(pending_.target_id);
    const std::string text =
        applied ? fmt::format("switched to {} at cycle {} (effective cycle {})", name, k, pending_.effective_cycle)
                : fmt::format("{} active from cycle {} (the bridge applies no controller now)", name,
                              pending_.effective_cycle);
    set_event(applied ? fmt::format("switch to {} at cycle {}", name, k)
                      : fmt::format("switch to {} from cycle {}", name, pending_.effective_cycle));
    reply_pending_switch(msg::RESULT_OK, text);
    return;
  }
  if (k >= pending_.effective_cycle && !pending_.deadline_set) {
    pending_.deadline_set = true;
    pending_.fail_at_t_s = sample.t_s() + settings_.switch_reply_timeout_s;
  }
  if (pending_.deadline_set && sample.t_s() >= pending_.fail_at_t_s - 1e-9)
    fail_pending_switch(fmt::format("the bridge still applies {} {:.1f} s after the effective cycle {} (the decision "
                                    "stays; switch back if needed)",
                                    display_name(sample.applied_controller_id()), settings_.switch_reply_timeout_s,
                                    pending_.effective_cycle));
}

void SupervisorCore::fail_pending_switch(std::string_view why) noexcept {
  if (!pending_.active) return;
  const std::string text = fmt::format("switch to {} failed: {}", display_name(pending_.target_id), why);
  set_event(text);
  reply_pending_switch(msg::RESULT_FAILED, text);
}

void SupervisorCore::reply_pending_switch(std::uint32_t result, const std::string& text) noexcept {
  pending_.active = false;
  for (ClientEntry& c : clients_)
    if (c.client_id == pending_.client_id && c.request_id == pending_.request_id) {
      reply(c, result, text);
      return;
    }
  ClientEntry orphan{pending_.client_id, pending_.request_id, false, {}};
  reply(orphan, result, text);
}

void SupervisorCore::check_failsafe(const msg::MotorState& sample) noexcept {
  if (!trajectory_active()) {
    in_failsafe_ = false;
    return;
  }
  const std::uint32_t mode = sample.bridge_mode();
  if (mode == msg::BRIDGE_APPLYING) {
    seen_applying_in_run_ = true;
    in_failsafe_ = false;
    return;
  }
  // Before the first applied command of a run the bridge is legitimately in failsafe (pretension or
  // ramping from the previous run); an e-stop of the bridge is not a controller failure.
  if (!seen_applying_in_run_ || mode == msg::BRIDGE_ESTOP) return;
  if (!in_failsafe_) {
    in_failsafe_ = true;
    failsafe_since_t_s_ = sample.t_s();
    ++failsafe_entries_total_;
    // Rate-limited (plant time): in wall mode on a loaded host the bridge may enter a short hold often.
    if (failsafe_entries_total_ == 1 || sample.t_s() - last_failsafe_log_t_s_ >= 1.0) {
      last_failsafe_log_t_s_ = sample.t_s();
      spdlog::warn("the motor bridge is in failsafe (mode {}) at cycle {} while running ({} times so far)", mode,
                   cycle_, failsafe_entries_total_);
    }
    return;
  }
  // (1e-9: plant times are sums of periods; 0.5 s after the first failsafe cycle is that cycle + 500.)
  if (sample.t_s() - failsafe_since_t_s_ >= settings_.fault_failsafe_s - 1e-9)
    enter_fault(fmt::format("bridge in failsafe for {:.2f} s: no live controller", sample.t_s() - failsafe_since_t_s_));
}

void SupervisorCore::check_starvation(const msg::MotorState& sample) noexcept {
  const std::uint64_t total = sample.commands_missing_total();
  const StarvationSnapshot now{sample.t_s(), sample.header().cycle(), total};
  const StarvationSnapshot* newest =
      starvation_count_ == 0 ? nullptr : &starvation_[(starvation_next_ + kStarvationSnapshots - 1) % kStarvationSnapshots];
  // Only while running on commands; a counter or clock that went back is a restarted bridge or plant.
  const bool watching = settings_.fault_starved_fraction > 0.0 && trajectory_active() && seen_applying_in_run_;
  const bool went_back = newest != nullptr && (total < newest->missing_total || now.cycle <= newest->cycle ||
                                               !(now.t_s > newest->t_s));
  if (!watching || went_back) {
    starvation_count_ = 0;
    starvation_next_ = 0;
    newest = nullptr;
    if (!watching) return;
  }
  const double spacing_s = settings_.fault_starved_window_s / static_cast<double>(kStarvationSnapshots - 1);
  if (newest != nullptr && now.t_s - newest->t_s < spacing_s - 1e-9) return;
  starvation_[starvation_next_] = now;
  starvation_next_ = (starvation_next_ + 1) % kStarvationSnapshots;
  if (starvation_count_ < kStarvationSnapshots) ++starvation_count_;
  if (starvation_count_ < kStarvationSnapshots) return;   // not a whole window yet
  const StarvationSnapshot& oldest = starvation_[starvation_next_];   // the slot written next
  const std::uint64_t cycles = now.cycle - oldest.cycle;
  if (cycles == 0) return;
  // Counters are untrusted: more missing commands than cycles is a forged or broken sample.
  const std::uint64_t missing = std::min(now.missing_total - oldest.missing_total, cycles);
  const double fraction = static_cast<double>(missing) / static_cast<double>(cycles);
  if (fraction > settings_.fault_starved_fraction)
    enter_fault(fmt::format("the loop is starved: {} of the last {} cycles ({:.1f} %, limit {:.1f} %) had no "
                            "command of the applied controller at the motor bridge in time",
                            missing, cycles, 100.0 * fraction, 100.0 * settings_.fault_starved_fraction));
}

void SupervisorCore::enter_fault(std::string_view why) noexcept {
  if (state_ == msg::SYSTEM_FAULT || state_ == msg::SYSTEM_ESTOP) return;
  state_ = msg::SYSTEM_FAULT;
  ++faults_total_;
  reference_id_ = 0;
  segment_ = msg::SEGMENT_NONE;
  if (have_reference_p_) hold_p_m_ = last_reference_p_m_;
  fail_pending_switch("fault");
  cancel_pending_run("fault");
  set_event(fmt::format("fault at cycle {}: {}", cycle_, why));
  spdlog::error("FAULT at cycle {}: {} (reference trajectory_id 0: the bridge's failsafe holds; `reset` to leave)",
                cycle_, why);
}

void SupervisorCore::fill_reference(std::uint64_t cycle, std::uint64_t origin_stamp_ns, double t_s,
                                    msg::Reference& out) noexcept {
  ReferenceSample s;
  switch (state_) {
    case msg::SYSTEM_RUNNING: {
      if (!run_started_) {
        run_started_ = true;
        track_start_s_ = t_s + approach_->duration_s();
      }
      const double tt = t_s - track_start_s_;
      trajectory_time_s_ = tt;
      // The same tolerance as the switch planning, so a switch at --at-s T and the segment agree.
      const double tol = 1e-9 * std::max(1.0, std::abs(t_s));
      if (tt < -tol) {
        s = approach_->sample(tt + approach_->duration_s());
        segment_ = msg::SEGMENT_APPROACH;
      } else if (tt <= track_->duration_s() + tol) {
        s = track_->sample(std::clamp(tt, 0.0, track_->duration_s()));
        segment_ = msg::SEGMENT_TRACK;
      } else {
        state_ = msg::SYSTEM_HOLD;
        segment_ = msg::SEGMENT_HOLD;
        hold_frozen_ = false;
        hold_p_m_ = track_->sample(track_->duration_s()).p_m;
        s.p_m = hold_p_m_;
        set_event(fmt::format("trajectory {} ended at cycle {}: holding its end", reference_id_, cycle_));
        spdlog::info("trajectory {} ended at cycle {}: holding its end point {}", reference_id_, cycle_,
                     cm_text(hold_p_m_));
      }
      break;
    }
    case msg::SYSTEM_HOLD:
      s.p_m = hold_p_m_;
      segment_ = msg::SEGMENT_HOLD;
      if (!hold_frozen_ && run_started_) trajectory_time_s_ = t_s - track_start_s_;
      break;
    default:  // idle, fault, e-stop: no reference (controllers must not command on it)
      s.p_m = have_reference_p_ ? last_reference_p_m_ : tip_p_m_;
      segment_ = msg::SEGMENT_NONE;
      reference_id_ = 0;
      if (state_ == msg::SYSTEM_IDLE) trajectory_time_s_ = 0.0;
      break;
  }
  out.header().cycle(cycle);
  out.header().origin_stamp_ns(origin_stamp_ns);
  out.t_s(trajectory_time_s_);
  out.p_WT_m(to_array(s.p_m));
  out.v_WT_mps(to_array(s.v_mps));
  out.a_WT_mps2(to_array(s.a_mps2));
  out.trajectory_id(reference_id_);
  out.segment(segment_);
  last_reference_p_m_ = s.p_m;
  have_reference_p_ = true;
}

}  // namespace cdcr::supervisor
