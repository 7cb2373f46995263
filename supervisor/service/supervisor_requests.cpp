// SupervisorCore: the clients' requests (run, switch, hold, e-stop, reset) and their replies.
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

// ---- requests -----------------------------------------------------------------------------------------

void SupervisorCore::queue_reply(const msg::SupervisorReply& reply) noexcept {
  if (reply_count_ == kReplyQueue) {
    // The node drains the queue after every request, so this means it stopped publishing.
    ++replies_dropped_total_;
    reply_head_ = (reply_head_ + 1) % kReplyQueue;
    --reply_count_;
    spdlog::warn("reply queue full: dropped the oldest reply ({} dropped so far)", replies_dropped_total_);
  }
  replies_[(reply_head_ + reply_count_) % kReplyQueue] = reply;
  ++reply_count_;
}

bool SupervisorCore::take_reply(msg::SupervisorReply& out) noexcept {
  if (reply_count_ == 0) return false;
  out = replies_[reply_head_];
  reply_head_ = (reply_head_ + 1) % kReplyQueue;
  --reply_count_;
  return true;
}

void SupervisorCore::reply(ClientEntry& client, std::uint32_t result, std::string_view message) noexcept {
  msg::SupervisorReply& r = client.reply;
  r = msg::SupervisorReply{};
  r.client_id(client.client_id);
  r.result(result);
  r.request_id(client.request_id);
  r.header().cycle(cycle_);
  dds::copy_to_field(r.message(), message);
  client.answered = true;
  if (result != msg::RESULT_OK) ++rejected_requests_total_;
  if (result == msg::RESULT_OK) spdlog::info("client {:08x} request {}: {}", client.client_id, client.request_id, message);
  else spdlog::warn("client {:08x} request {} refused ({}): {}", client.client_id, client.request_id, result, message);
  queue_reply(r);
}

void SupervisorCore::handle_request(const msg::SupervisorRequest& request, std::uint64_t now_ns) noexcept {
  ClientEntry* client = nullptr;
  for (ClientEntry& c : clients_)
    if (c.client_id == request.client_id() && c.client_id != 0) client = &c;
  if (client != nullptr) {
    if (request.request_id() == client->request_id) {
      // A client resends until it hears back (its first request may precede the reply's match):
      // answer again, never execute twice.
      if (client->answered) queue_reply(client->reply);
      return;
    }
    if (request.request_id() < client->request_id) {
      spdlog::debug("client {:08x}: stale request {} ignored (last {})", request.client_id(), request.request_id(),
                    client->request_id);
      return;
    }
  } else {
    client = &clients_[next_client_slot_];
    next_client_slot_ = (next_client_slot_ + 1) % kMaxClients;
  }
  client->client_id = request.client_id();
  client->request_id = request.request_id();
  client->answered = false;
  ++requests_total_;
  try {
    handle_new_request(request, *client, now_ns);
  } catch (const std::exception& e) {
    reply(*client, msg::RESULT_FAILED, e.what());
  }
}

void SupervisorCore::handle_new_request(const msg::SupervisorRequest& request, ClientEntry& client,
                                        std::uint64_t now_ns) {
  const auto& arg = request.argument();
  if (std::find(arg.begin(), arg.end(), '\0') == arg.end()) {
    reply(client, msg::RESULT_INVALID_ARGUMENT, "the request's argument is not NUL-terminated");
    return;
  }
  const std::string_view argument = dds::field_view(arg);
  switch (request.command()) {
    case msg::COMMAND_STATUS: reply(client, msg::RESULT_OK, status_summary()); return;
    case msg::COMMAND_SWITCH: request_switch(client, argument, request.at_trajectory_time_s(), now_ns); return;
    case msg::COMMAND_RUN: {
      const double d = request.duration_s();
      request_run(client, argument, d > 0.0 ? d : settings_.trajectory_duration_s, request.at_cycle());
      return;
    }
    case msg::COMMAND_HOLD: request_hold(client); return;
    case msg::COMMAND_ESTOP: request_estop(client); return;
    case msg::COMMAND_RESET: request_reset(client); return;
    default:
      reply(client, msg::RESULT_UNKNOWN_COMMAND, fmt::format("unknown command {}", request.command()));
      return;
  }
}

std::string SupervisorCore::status_summary() const {
  std::string text = fmt::format("state {}, segment {}", state_name(state_), segment_name(segment_));
  if (reference_id_ != 0) text += fmt::format(", trajectory {} at {:.3f} s", reference_id_, trajectory_time_s_);
  text += fmt::format(", cycle {}, active {}, standby {}", cycle_, display_name(active_id_), display_name(standby_id_));
  if (pending_.active)
    text += fmt::format(", switch to {} at cycle {}", display_name(pending_.target_id), pending_.effective_cycle);
  if (pending_run_.active)
    text += fmt::format(", run {} at cycle {}", pending_run_.track->name(), pending_run_.start_cycle);
  text += fmt::format("; last event: {}", last_event());
  return text;
}

bool SupervisorCore::reachable(const Vec3& p_WT_m, Vec3& q) const noexcept {
  if (!p_WT_m.allFinite()) return false;
  if (!model_.configuration_from_tip(p_WT_m, q)) return false;
  return q.z() >= settings_.min_arc_length_m && q.z() <= settings_.max_arc_length_m;
}

std::string SupervisorCore::check_reachable(const Trajectory& trajectory) const {
  const double d = trajectory.duration_s();
  // At most ~1e6 samples: a 10-minute file at 1 ms is 6e5 inverse kinematics, a few tens of ms.
  const double step = std::max(settings_.reachability_step_s, d / 1e6);
  const auto n = static_cast<std::uint64_t>(std::ceil(d / step));
  Vec3 q;
  for (std::uint64_t i = 0; i <= n; ++i) {
    const double t = std::min(d, static_cast<double>(i) * step);
    const ReferenceSample s = trajectory.sample(t);
    if (!s.p_m.allFinite() || !s.v_mps.allFinite() || !s.a_mps2.allFinite())
      return fmt::format("trajectory {} is not finite at t = {:.3f} s", trajectory.name(), t);
    if (!reachable(s.p_m, q))
      return fmt::format("trajectory {} leaves the workspace at t = {:.3f} s: {} (arc length within [{}, {}] m needed)",
                         trajectory.name(), t, cm_text(s.p_m), settings_.min_arc_length_m, settings_.max_arc_length_m);
  }
  return {};
}

void SupervisorCore::request_run(ClientEntry& client, std::string_view argument, double duration_s,
                                 std::uint64_t at_cycle) {
  if (state_ == msg::SYSTEM_ESTOP || state_ == msg::SYSTEM_FAULT) {
    reply(client, msg::RESULT_REJECTED, fmt::format("run refused in state {}: reset first", state_name(state_)));
    return;
  }
  if (!have_bridge_state_) {   // its first state may keep a decision or an e-stop (adopt_bridge_decision)
    reply(client, msg::RESULT_REJECTED, "run refused: no cdcr/motor_state from the motor bridge yet");
    return;
  }
  // A run needs the loop: with a service LOST (killed, a restarted plant not stepping yet) it would be
  // accepted and tracked by nothing (issue 14).
  for (const TopicService* s : {&plant_, &bridge_, &estimator_})
    if (s->health == msg::HEALTH_LOST) {
      reply(client, msg::RESULT_REJECTED,
            fmt::format("run refused: {} is lost (nothing received for more than {} s)", topic_service_name(s->id),
                        settings_.lost_after_s));
      return;
    }
  if (argument.empty()) {
    reply(client, msg::RESULT_INVALID_ARGUMENT, "run needs a trajectory: circle, spiral or the name of a CSV file in supervisor.trajectory_dir");
    return;
  }
  if (pending_run_.active) {
    // One planned start at a time: a second one would make the first's cycle meaningless.
    reply(client, msg::RESULT_BUSY, fmt::format("a run of {} at cycle {} is pending", pending_run_.track->name(),
                                                pending_run_.start_cycle));
    return;
  }
  if (at_cycle != 0 && at_cycle <= cycle_) {
    reply(client, msg::RESULT_REJECTED,
          fmt::format("run at cycle {} refused: cycle {} is already past (now cycle {})", at_cycle, at_cycle, cycle_));
    return;
  }
  std::unique_ptr<Trajectory> track;
  try {
    track = make_requested_trajectory(argument, settings_.trajectory_dir, duration_s);
  } catch (const std::exception& e) {
    reply(client, msg::RESULT_INVALID_ARGUMENT, e.what());
    return;
  }
  if (std::string why = check_reachable(*track); !why.empty()) {
    reply(client, msg::RESULT_INVALID_ARGUMENT, why);
    return;
  }
  if (!have_tip_) {
    reply(client, msg::RESULT_REJECTED, "no valid cdcr/tip_state from the estimator yet: cannot plan the approach");
    return;
  }
  Vec3 q_from, q_to;
  if (!reachable(tip_p_m_, q_from)) {
    reply(client, msg::RESULT_INVALID_ARGUMENT,
          fmt::format("the tip at {} is outside the workspace: no approach from there", cm_text(tip_p_m_)));
    return;
  }
  if (at_cycle != 0) {
    // The approach is planned at the start from the tip of then; this one only gives its duration
    // (ramp + hold, the same from any tip) for switches planned against the pending run.
    reachable(track->sample(0.0).p_m, q_to);   // checked above with the whole trajectory
    const double approach_s =
        make_configuration_blend(model_, q_from, q_to, settings_.approach_ramp_s, settings_.approach_hold_s)->duration_s();
    const std::string name(track->name());
    const double track_s = track->duration_s();
    pending_run_.track = std::move(track);
    pending_run_.start_cycle = at_cycle;
    pending_run_.approach_s = approach_s;
    pending_run_.active = true;
    set_event(fmt::format("run {} planned at cycle {}", name, at_cycle));
    reply(client, msg::RESULT_OK,
          fmt::format("run {} accepted: starts at cycle {} (now cycle {}) with a {:.1f} s approach from the tip "
                      "of then, then {:.3f} s tracked",
                      name, at_cycle, cycle_, approach_s, track_s));
    return;
  }
  const Vec3 from_m = tip_p_m_;
  if (std::string why = start_run(track); !why.empty()) {
    reply(client, msg::RESULT_INVALID_ARGUMENT, why);
    return;
  }
  reply(client, msg::RESULT_OK,
        fmt::format("running {} as trajectory {}: approach {:.1f} s from {} to {}, then {:.3f} s tracked",
                    track_->name(), run_id_, approach_->duration_s(), cm_text(from_m),
                    cm_text(track_->sample(0.0).p_m), track_->duration_s()));
}

std::string SupervisorCore::start_run(std::unique_ptr<Trajectory>& track) {
  Vec3 q_from, q_to;
  if (!have_tip_) return "no valid cdcr/tip_state from the estimator: cannot plan the approach";
  if (!reachable(tip_p_m_, q_from))
    return fmt::format("the tip at {} is outside the workspace: no approach from there", cm_text(tip_p_m_));
  const Vec3 start_m = track->sample(0.0).p_m;
  reachable(start_m, q_to);   // the caller checked the whole trajectory
  approach_ = make_configuration_blend(model_, q_from, q_to, settings_.approach_ramp_s, settings_.approach_hold_s);
  track_ = std::move(track);
  if (++last_trajectory_id_ == 0) ++last_trajectory_id_;
  run_id_ = reference_id_ = last_trajectory_id_;
  state_ = msg::SYSTEM_RUNNING;
  segment_ = msg::SEGMENT_APPROACH;
  run_started_ = false;
  hold_frozen_ = false;
  seen_applying_in_run_ = false;
  in_failsafe_ = false;
  trajectory_time_s_ = -approach_->duration_s();
  set_event(fmt::format("run {} (trajectory {})", track_->name(), run_id_));
  spdlog::info("running {} as trajectory {} from cycle {}: approach {:.1f} s from {} to {}, then {:.3f} s tracked",
               track_->name(), run_id_, cycle_ + 1, approach_->duration_s(), cm_text(tip_p_m_), cm_text(start_m),
               track_->duration_s());
  return {};
}

void SupervisorCore::start_pending_run(std::uint64_t k) noexcept {
  pending_run_.active = false;
  if (k != pending_run_.start_cycle)   // wall mode: motor_state of the start cycle overwritten
    spdlog::warn("run {} planned at cycle {} starts at cycle {} (the planned cycle's motor_state was not seen)",
                 pending_run_.track->name(), pending_run_.start_cycle, k);
  // The estimate of cycle k-1; else the newest older one (logged: then the start depends on timing).
  const TipRecord* from = nullptr;
  for (const TipRecord& r : tip_history_) {
    if (r.cycle == 0 || r.cycle >= k) continue;
    if (from == nullptr || r.cycle > from->cycle) from = &r;
  }
  if (from != nullptr) {
    tip_p_m_ = from->p_m;   // the newest estimate (maybe of cycle k) comes back with the next tip_state
    tip_cycle_ = from->cycle;
  }
  if (have_tip_ && (from == nullptr || from->cycle + 1 != k)) {
    ++runs_started_from_old_tip_total_;
    spdlog::warn("run {} at cycle {}: approach planned from the tip estimate of cycle {}, not {} (not received in "
                 "time): this run depends on message timing ({} such starts)",
                 pending_run_.track->name(), k, tip_cycle_, k - 1, runs_started_from_old_tip_total_);
  }
  // cycle_ is still k-1 here: start_run's "from cycle" is then k, as for an immediate run.
  std::string why;
  try {
    why = start_run(pending_run_.track);
  } catch (const std::exception& e) {   // the approach's allocation: once per run
    why = e.what();
  }
  if (!why.empty()) {
    set_event(fmt::format("run planned at cycle {} failed", pending_run_.start_cycle));
    spdlog::error("run {} planned at cycle {} did not start: {}", pending_run_.track ? pending_run_.track->name() : "",
                  pending_run_.start_cycle, why);
  }
  pending_run_.track.reset();
}

void SupervisorCore::cancel_pending_run(std::string_view why) noexcept {
  if (!pending_run_.active) return;
  pending_run_.active = false;
  spdlog::warn("run {} planned at cycle {} cancelled: {}", pending_run_.track->name(), pending_run_.start_cycle, why);
  pending_run_.track.reset();
}

void SupervisorCore::request_switch(ClientEntry& client, std::string_view name, double at_s, std::uint64_t now_ns) {
  if (state_ == msg::SYSTEM_ESTOP) {
    reply(client, msg::RESULT_REJECTED, "switch refused during an e-stop: reset first");
    return;
  }
  if (!have_bridge_state_) {
    reply(client, msg::RESULT_REJECTED, "switch refused: no cdcr/motor_state from the motor bridge yet");
    return;
  }
  if (pending_.active && pending_.target_id == dds::controller_id_of(name)) {
    // The same switch again (a client that lost its first one, e.g. a retried script step): this
    // client gets the confirmation instead; the plan is unchanged.
    spdlog::info("client {:08x} waits for the pending switch to {} at cycle {} (was client {:08x})", client.client_id,
                 display_name(pending_.target_id), pending_.effective_cycle, pending_.client_id);
    pending_.client_id = client.client_id;
    pending_.request_id = client.request_id;
    return;
  }
  if (pending_.active) {
    reply(client, msg::RESULT_BUSY, fmt::format("a switch to {} at cycle {} is pending",
                                                display_name(pending_.target_id), pending_.effective_cycle));
    return;
  }
  if (name.empty()) {
    reply(client, msg::RESULT_INVALID_ARGUMENT, "switch needs a controller name");
    return;
  }
  const std::uint32_t id = dds::controller_id_of(name);
  const ControllerEntry* c = find_controller(id);
  if (c == nullptr || c->last_status_ns == 0) {
    reply(client, msg::RESULT_INVALID_ARGUMENT, fmt::format("controller '{}' is unknown (no cdcr/controller_status from it)", name));
    return;
  }
  if (!controller_alive(id, now_ns)) {
    reply(client, msg::RESULT_INVALID_ARGUMENT,
          fmt::format("controller '{}' is not alive: no status for {:.1f} s (limit {:.1f} s)", name,
                      seconds_between(c->last_status_ns, now_ns), settings_.controller_alive_s));
    return;
  }
  if (id == active_id_) {
    reply(client, msg::RESULT_OK, fmt::format("{} is already active", name));
    return;
  }
  std::uint64_t effective = cycle_ + settings_.switch_lead_cycles;
  if (at_s >= 0.0 && pending_run_.active) {
    // Against the run that starts at its planned cycle: the cycle where its track reaches at_s, from
    // the planned cycle alone, so a lockstep run's switch cycle does not depend on when this came.
    if (!(period_s_ > 0.0)) {
      reply(client, msg::RESULT_REJECTED, "the control period is not known yet (fewer than two cycles seen)");
      return;
    }
    if (at_s > pending_run_.track->duration_s()) {
      reply(client, msg::RESULT_INVALID_ARGUMENT, fmt::format("--at-s {} is beyond the planned trajectory's end ({} s)",
                                                              at_s, pending_run_.track->duration_s()));
      return;
    }
    // The start cycle has trajectory time -approach_s.
    effective = pending_run_.start_cycle +
                static_cast<std::uint64_t>(std::ceil((at_s + pending_run_.approach_s) / period_s_ - 1e-9));
  } else if (at_s >= 0.0) {
    if (state_ != msg::SYSTEM_RUNNING || !track_) {
      reply(client, msg::RESULT_REJECTED,
            fmt::format("--at-s needs a running trajectory (state {})", state_name(state_)));
      return;
    }
    if (!(period_s_ > 0.0)) {
      reply(client, msg::RESULT_REJECTED, "the control period is not known yet (fewer than two cycles seen)");
      return;
    }
    if (at_s > track_->duration_s()) {
      reply(client, msg::RESULT_INVALID_ARGUMENT,
            fmt::format("--at-s {} is beyond the trajectory's end ({} s)", at_s, track_->duration_s()));
      return;
    }
    // Trajectory time of the last cycle seen; before the run's first cycle, the next cycle starts
    // the approach at -approach duration.
    const double t_now = run_started_ ? cycle_t_s_ - track_start_s_ : -approach_->duration_s() - period_s_;
    const double cycles = std::ceil((at_s - t_now) / period_s_ - 1e-9);
    if (!(cycles >= static_cast<double>(settings_.switch_min_lead_cycles))) {
      reply(client, msg::RESULT_INVALID_ARGUMENT,
            fmt::format("trajectory time {} s is {:.0f} cycles ahead (now {:.3f} s), fewer than the minimum {}", at_s,
                        cycles, t_now, settings_.switch_min_lead_cycles));
      return;
    }
    effective = cycle_ + static_cast<std::uint64_t>(cycles);
  }
  const std::uint32_t previous = active_id_;
  const std::uint32_t standby = previous != 0 ? previous : pick_standby(id, 0, now_ns);
  pending_ = PendingSwitch{true, client.client_id, client.request_id, id, effective, 0.0, false, true, standby};
  if (pending_run_.active && last_applied_id_ != previous) {
    // Nothing applies the current active controller yet (idle before the planned run): a controller
    // is active when named from the effective cycle on or when the bridge applies it, so a decision
    // naming the new one now would leave the current one in shadow until then and the run without
    // commands. The decision goes out once the bridge applies the current one (on_motor_state).
    pending_.published = false;
  } else {
    set_decision(id, standby, effective);
  }
  set_event(fmt::format("switch from {} to {} planned at cycle {}", display_name(previous), name, effective));
  spdlog::info("switch from {} to {} planned at cycle {} (now {})", display_name(previous), name, effective, cycle_);
}

void SupervisorCore::request_hold(ClientEntry& client) {
  if (state_ == msg::SYSTEM_ESTOP || state_ == msg::SYSTEM_FAULT) {
    reply(client, msg::RESULT_REJECTED, fmt::format("hold refused in state {}: reset first", state_name(state_)));
    return;
  }
  cancel_pending_run("hold requested");
  if (state_ == msg::SYSTEM_HOLD) {
    reply(client, msg::RESULT_OK, fmt::format("already holding at {}", cm_text(hold_p_m_)));
    return;
  }
  if (state_ == msg::SYSTEM_RUNNING) {
    hold_p_m_ = have_reference_p_ && run_started_ ? last_reference_p_m_ : tip_p_m_;
  } else {  // idle: hold where the tip is, as a new reference
    Vec3 q;
    if (!have_tip_) {
      reply(client, msg::RESULT_REJECTED, "no valid cdcr/tip_state from the estimator yet: nothing to hold");
      return;
    }
    if (!reachable(tip_p_m_, q)) {
      reply(client, msg::RESULT_INVALID_ARGUMENT, fmt::format("the tip at {} is outside the workspace", cm_text(tip_p_m_)));
      return;
    }
    hold_p_m_ = tip_p_m_;
    if (++last_trajectory_id_ == 0) ++last_trajectory_id_;
    run_id_ = reference_id_ = last_trajectory_id_;
    trajectory_time_s_ = 0.0;
    seen_applying_in_run_ = false;
    in_failsafe_ = false;
  }
  state_ = msg::SYSTEM_HOLD;
  segment_ = msg::SEGMENT_HOLD;
  hold_frozen_ = true;
  set_event(fmt::format("hold at {} (cycle {})", cm_text(hold_p_m_), cycle_));
  reply(client, msg::RESULT_OK, fmt::format("holding at {} (trajectory {})", cm_text(hold_p_m_), reference_id_));
}

void SupervisorCore::request_estop(ClientEntry& client) {
  if (state_ == msg::SYSTEM_ESTOP) {
    reply(client, msg::RESULT_OK, "already in e-stop");
    return;
  }
  enter_estop();
  ++estops_total_;
  set_event(fmt::format("e-stop at cycle {}", cycle_));
  spdlog::warn("E-STOP at cycle {}", cycle_);
  reply(client, msg::RESULT_OK, fmt::format("e-stop at cycle {}: zero torque until reset", cycle_));
}

void SupervisorCore::enter_estop() noexcept {
  state_ = msg::SYSTEM_ESTOP;
  reference_id_ = 0;
  segment_ = msg::SEGMENT_NONE;
  if (have_reference_p_) hold_p_m_ = last_reference_p_m_;
  fail_pending_switch("e-stop");
  cancel_pending_run("e-stop");
  decision_dirty_ = true;   // the flag changes
}

void SupervisorCore::request_reset(ClientEntry& client) {
  if (state_ == msg::SYSTEM_IDLE) {
    reply(client, msg::RESULT_OK, "already idle");
    return;
  }
  if (state_ != msg::SYSTEM_ESTOP && state_ != msg::SYSTEM_FAULT) {
    reply(client, msg::RESULT_REJECTED,
          fmt::format("reset only leaves fault or e-stop (state {}): use hold or estop", state_name(state_)));
    return;
  }
  if (state_ == msg::SYSTEM_ESTOP) {
    decision_dirty_ = true;
    estop_released_t_s_ = cycle_t_s_;   // the bridge leaves its e-stop a few cycles later
  }
  const std::string_view from = state_name(state_);
  state_ = msg::SYSTEM_IDLE;
  reference_id_ = 0;
  segment_ = msg::SEGMENT_NONE;
  trajectory_time_s_ = 0.0;
  set_event(fmt::format("reset from {} at cycle {}", from, cycle_));
  reply(client, msg::RESULT_OK, fmt::format("reset from {}: idle", from));
}

}  // namespace cdcr::supervisor
