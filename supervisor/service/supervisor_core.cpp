#include "supervisor/service/supervisor_core.hpp"

#include "services/controller_names.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include "services/config.hpp"
#include "services/node.hpp"

namespace cdcr::supervisor {
namespace {

constexpr double kNsPerS = 1e9;

double seconds_between(std::uint64_t earlier_ns, std::uint64_t later_ns) noexcept {
  return later_ns > earlier_ns ? static_cast<double>(later_ns - earlier_ns) / kNsPerS : 0.0;
}

Vec3 to_vec(const std::array<double, 3>& a) noexcept { return {a[0], a[1], a[2]}; }
std::array<double, 3> to_array(const Vec3& v) noexcept { return {v.x(), v.y(), v.z()}; }

std::string_view topic_service_name(std::uint32_t id) noexcept {
  switch (id) {
    case msg::SERVICE_ID_PLANT: return "the plant";
    case msg::SERVICE_ID_MOTOR_BRIDGE: return "the motor bridge";
    case msg::SERVICE_ID_IMU_ESTIMATOR: return "the estimator";
    default: return "a service";
  }
}

std::string cm_text(const Vec3& p_m) {
  return fmt::format("({:.2f}, {:.2f}, {:.2f}) cm", p_m.x() * kCmPerM, p_m.y() * kCmPerM, p_m.z() * kCmPerM);
}

}  // namespace

SupervisorSettings SupervisorSettings::from_config(const YAML::Node& root, const std::string& origin) {
  const dds::ConfigSection s(root, "supervisor", origin);
  s.allow_only({"approach_ramp_s", "approach_hold_s", "switch_lead_cycles", "switch_min_lead_cycles",
                "switch_reply_timeout_s", "status_period_s", "trajectory_duration_s", "trajectory_dir", "default_active",
                "default_standby", "controller_alive_s", "health", "fault", "workspace", "reachability_step_s"});
  SupervisorSettings out;
  out.approach_ramp_s = s.number("approach_ramp_s", out.approach_ramp_s, 0.0, 600.0);
  out.approach_hold_s = s.number("approach_hold_s", out.approach_hold_s, 0.0, 600.0);
  out.switch_lead_cycles = static_cast<std::uint64_t>(
      s.integer("switch_lead_cycles", static_cast<long long>(out.switch_lead_cycles), 1, 1'000'000));
  out.switch_min_lead_cycles = static_cast<std::uint64_t>(
      s.integer("switch_min_lead_cycles", static_cast<long long>(out.switch_min_lead_cycles), 1, 1'000'000));
  out.switch_reply_timeout_s = s.number("switch_reply_timeout_s", out.switch_reply_timeout_s, 0.01, 600.0);
  out.status_period_s = s.number("status_period_s", out.status_period_s, 0.001, 10.0);
  out.trajectory_duration_s = s.number("trajectory_duration_s", out.trajectory_duration_s, 0.001, 86400.0);
  if (const std::string dir = s.text("trajectory_dir", ""); !dir.empty()) {
    const std::filesystem::path p(dir);
    // Relative to the file that says it, so a preset works from any working folder.
    out.trajectory_dir = p.is_absolute() || origin == "defaults" ? p : std::filesystem::path(origin).parent_path() / p;
    std::error_code ec;
    if (!std::filesystem::is_directory(out.trajectory_dir, ec))
      throw std::invalid_argument(fmt::format("{} = '{}' is not a folder ({})", s.where("trajectory_dir"), dir,
                                              out.trajectory_dir.string()));
  }
  out.default_active = s.text("default_active", out.default_active);
  out.default_standby = s.text("default_standby", out.default_standby);
  out.controller_alive_s = s.number("controller_alive_s", out.controller_alive_s, 0.01, 60.0);
  out.reachability_step_s = s.number("reachability_step_s", out.reachability_step_s, 1e-4, 1.0);

  const dds::ConfigSection health(root["supervisor"] ? root["supervisor"] : YAML::Node(), "health",
                                  origin + ": supervisor");
  health.allow_only({"lost_after_s", "deadline_window_s"});
  out.lost_after_s = health.number("lost_after_s", out.lost_after_s, 0.01, 60.0);
  out.deadline_window_s = health.number("deadline_window_s", out.deadline_window_s, 0.01, 600.0);

  const dds::ConfigSection fault(root["supervisor"] ? root["supervisor"] : YAML::Node(), "fault",
                                 origin + ": supervisor");
  fault.allow_only({"after_lost_s", "failsafe_s", "starved_fraction", "starved_window_s", "tracking_error_m",
                    "tracking_error_s"});
  out.fault_after_lost_s = fault.number("after_lost_s", out.fault_after_lost_s, 0.0, 600.0);
  out.fault_failsafe_s = fault.number("failsafe_s", out.fault_failsafe_s, 0.0, 600.0);
  out.fault_starved_fraction = fault.number("starved_fraction", out.fault_starved_fraction, 0.0, 1.0);
  out.fault_starved_window_s = fault.number("starved_window_s", out.fault_starved_window_s, 0.01, 600.0);
  out.fault_tracking_error_m = fault.number("tracking_error_m", out.fault_tracking_error_m, 0.0, 1.0);
  out.fault_tracking_error_s = fault.number("tracking_error_s", out.fault_tracking_error_s, 0.0, 600.0);

  const dds::ConfigSection ws(root["supervisor"] ? root["supervisor"] : YAML::Node(), "workspace",
                              origin + ": supervisor");
  ws.allow_only({"min_arc_length_m", "max_arc_length_m"});
  out.min_arc_length_m = ws.number("min_arc_length_m", out.min_arc_length_m, 0.0, 10.0);
  out.max_arc_length_m = ws.number("max_arc_length_m", out.max_arc_length_m, 0.0, 10.0);
  if (!(out.max_arc_length_m > out.min_arc_length_m))
    throw std::invalid_argument(fmt::format("{} = {} must be above workspace.min_arc_length_m = {}",
                                            ws.where("max_arc_length_m"), out.max_arc_length_m,
                                            out.min_arc_length_m));
  if (!out.default_active.empty() && out.default_active == out.default_standby)
    throw std::invalid_argument(fmt::format("{} = '{}' must differ from supervisor.default_active",
                                            s.where("default_standby"), out.default_standby));
  return out;
}

SupervisorCore::SupervisorCore(SupervisorSettings settings, const model::NominalParams& model)
    : settings_(std::move(settings)), model_(model) {
  if (!(settings_.max_arc_length_m > settings_.min_arc_length_m))
    throw std::invalid_argument("supervisor.workspace.max_arc_length_m must be above min_arc_length_m");
  plant_.id = msg::SERVICE_ID_PLANT;
  bridge_.id = msg::SERVICE_ID_MOTOR_BRIDGE;
  estimator_.id = msg::SERVICE_ID_IMU_ESTIMATOR;
  auto_assign_ = settings_.default_active.empty();
  // Named defaults go out with the bridge's first state (take_active_controller), whatever the start
  // order: a launch file's choice must not depend on it.
  if (!settings_.default_active.empty()) active_id_ = dds::controller_id_of(settings_.default_active);
  if (!settings_.default_standby.empty()) standby_id_ = dds::controller_id_of(settings_.default_standby);
  decision_dirty_ = active_id_ != 0 || standby_id_ != 0;
  set_event("started");
}

// ---- names --------------------------------------------------------------------------------------------

std::string_view SupervisorCore::state_name(std::uint32_t state) noexcept {
  switch (state) {
    case msg::SYSTEM_IDLE: return "idle";
    case msg::SYSTEM_RUNNING: return "running";
    case msg::SYSTEM_HOLD: return "hold";
    case msg::SYSTEM_FAULT: return "fault";
    case msg::SYSTEM_ESTOP: return "estop";
    default: return "unknown";
  }
}

std::string_view SupervisorCore::segment_name(std::uint32_t segment) noexcept {
  switch (segment) {
    case msg::SEGMENT_NONE: return "none";
    case msg::SEGMENT_APPROACH: return "approach";
    case msg::SEGMENT_TRACK: return "track";
    case msg::SEGMENT_HOLD: return "hold";
    default: return "unknown";
  }
}

std::string_view SupervisorCore::health_name(std::uint32_t health) noexcept {
  switch (health) {
    case msg::HEALTH_UNKNOWN: return "unknown";
    case msg::HEALTH_OK: return "ok";
    case msg::HEALTH_DEGRADED: return "degraded";
    case msg::HEALTH_LOST: return "lost";
    case msg::HEALTH_SATURATED: return "saturated";
    default: return "invalid";
  }
}

std::string_view SupervisorCore::last_event() const noexcept { return dds::field_view(last_event_); }

std::string_view SupervisorCore::controller_name(std::uint32_t id) const noexcept {
  const ControllerEntry* c = find_controller(id);
  return c ? dds::field_view(c->name) : std::string_view{};
}

std::string_view SupervisorCore::known_name(std::uint32_t id) const noexcept {
  if (id == 0) return {};
  if (const std::string_view name = controller_name(id); !name.empty()) return name;
  if (!settings_.default_active.empty() && id == dds::controller_id_of(settings_.default_active))
    return settings_.default_active;
  if (!settings_.default_standby.empty() && id == dds::controller_id_of(settings_.default_standby))
    return settings_.default_standby;
  return {};
}

std::string SupervisorCore::display_name(std::uint32_t id) const {
  if (id == 0) return "none";
  if (const std::string_view name = known_name(id); !name.empty()) return std::string(name);
  return fmt::format("0x{:08x}", id);
}

void SupervisorCore::set_event(std::string_view text) noexcept { dds::copy_to_field(last_event_, text); }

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

// ---- other inputs -------------------------------------------------------------------------------------

void SupervisorCore::on_tip_state(const msg::TipState& sample, std::uint64_t now_ns) noexcept {
  estimator_.seen = true;
  estimator_.last_seen_ns = now_ns;
  last_tip_ns_ = now_ns;
  const Vec3 p = to_vec(sample.p_WT_m());
  if ((sample.status_flags() & msg::TIP_VALID) != 0 && p.allFinite()) {
    have_tip_ = true;
    tip_p_m_ = p;
    tip_cycle_ = sample.header().cycle();
    tip_history_[tip_history_next_] = TipRecord{tip_cycle_, p};
    tip_history_next_ = (tip_history_next_ + 1) % kTipHistory;
    check_tracking_error(p);
  }
}

void SupervisorCore::check_tracking_error(const Vec3& p_WT_m) noexcept {
  if (settings_.fault_tracking_error_m <= 0.0 || !trajectory_active() || !have_reference_p_) {
    off_track_ = false;
    return;
  }
  const double error_m = (p_WT_m - last_reference_p_m_).norm();
  if (error_m <= settings_.fault_tracking_error_m) {
    off_track_ = false;
    return;
  }
  if (!off_track_) {
    off_track_ = true;
    off_track_since_t_s_ = cycle_t_s_;
    off_track_peak_m_ = error_m;
    spdlog::warn("the tip is {:.1f} cm from the reference at cycle {} (limit {:.1f} cm)", error_m * kCmPerM, cycle_,
                 settings_.fault_tracking_error_m * kCmPerM);
    return;
  }
  off_track_peak_m_ = std::max(off_track_peak_m_, error_m);
  if (cycle_t_s_ - off_track_since_t_s_ >= settings_.fault_tracking_error_s - 1e-9)
    enter_fault(fmt::format("the tip more than {:.1f} cm from the reference for {:.2f} s (up to {:.1f} cm)",
                            settings_.fault_tracking_error_m * kCmPerM, cycle_t_s_ - off_track_since_t_s_,
                            off_track_peak_m_ * kCmPerM));
}

void SupervisorCore::on_ground_truth(std::uint64_t now_ns) noexcept {
  plant_has_ground_truth_ = true;
  plant_.seen = true;
  plant_.last_seen_ns = now_ns;
}

SupervisorCore::ControllerEntry* SupervisorCore::find_controller(std::uint32_t id) noexcept {
  if (id == 0) return nullptr;
  for (ControllerEntry& c : controllers_)
    if (c.id == id) return &c;
  return nullptr;
}

const SupervisorCore::ControllerEntry* SupervisorCore::find_controller(std::uint32_t id) const noexcept {
  return const_cast<SupervisorCore*>(this)->find_controller(id);
}

SupervisorCore::ControllerEntry* SupervisorCore::controller_slot(std::uint32_t id, std::uint64_t /*now_ns*/) noexcept {
  if (id == 0) return nullptr;
  if (ControllerEntry* c = find_controller(id)) return c;
  for (ControllerEntry& c : controllers_)
    if (c.id == 0) {
      c = ControllerEntry{};
      c.id = id;
      return &c;
    }
  if (++controllers_dropped_total_ == 1 || controllers_dropped_total_ % 1000 == 0)
    spdlog::warn("more than {} controllers: samples of {:08x} ignored ({} so far)", kMaxControllers, id,
                 controllers_dropped_total_);
  return nullptr;
}

void SupervisorCore::on_controller_status(const msg::ControllerStatus& sample, std::uint64_t now_ns) noexcept {
  ControllerEntry* c = controller_slot(sample.controller_id(), now_ns);
  if (c == nullptr) return;
  const bool is_new = c->last_status_ns == 0;
  c->name = sample.name();
  c->name.back() = '\0';   // a name that is not NUL-terminated is cut, not read past
  c->lifecycle = sample.lifecycle();
  c->role = sample.role();
  c->invalid_inputs_total = sample.invalid_inputs_total();
  c->last_status_ns = now_ns;
  if (is_new) spdlog::info("controller {} ({:08x}) seen", dds::field_view(c->name), c->id);
}

void SupervisorCore::on_cable_cmd(const msg::CableCmd& sample, std::uint64_t now_ns) noexcept {
  ControllerEntry* c = controller_slot(sample.controller_id(), now_ns);
  if (c == nullptr) return;
  const std::uint64_t k = sample.header().cycle();
  if (c->last_cmd_cycle != 0 && k > c->last_cmd_cycle + 1) {
    c->gaps_total += k - c->last_cmd_cycle - 1;
    c->last_gap_ns = now_ns;
  }
  c->last_cmd_cycle = k;
  c->last_cmd_ns = now_ns;
}

bool SupervisorCore::controller_alive(std::uint32_t id, std::uint64_t now_ns) const noexcept {
  const ControllerEntry* c = find_controller(id);
  return c != nullptr && c->last_status_ns != 0 &&
         seconds_between(c->last_status_ns, now_ns) <= settings_.controller_alive_s;
}

std::uint32_t SupervisorCore::pick_standby(std::uint32_t exclude_a, std::uint32_t exclude_b,
                                           std::uint64_t now_ns) const noexcept {
  for (const ControllerEntry& c : controllers_)
    if (c.id != 0 && c.id != exclude_a && c.id != exclude_b && c.health != msg::HEALTH_LOST &&
        controller_alive(c.id, now_ns))
      return c.id;
  return 0;
}

void SupervisorCore::set_decision(std::uint32_t active, std::uint32_t standby, std::uint64_t effective_cycle) noexcept {
  if (standby == active) standby = 0;
  if (active == active_id_ && standby == standby_id_ && effective_cycle == effective_cycle_) return;
  active_id_ = active;
  standby_id_ = standby;
  effective_cycle_ = effective_cycle;
  decision_dirty_ = true;
  spdlog::info("active controller {} (standby {}) from cycle {}", display_name(active), display_name(standby),
               effective_cycle);
}

bool SupervisorCore::take_active_controller(msg::ActiveController& out) noexcept {
  // Not before the bridge's first state: it may already obey a decision to keep (adopt_bridge_decision).
  if (!decision_dirty_ || !have_bridge_state_) return false;
  decision_dirty_ = false;
  out = msg::ActiveController{};
  out.header().cycle(cycle_);
  out.active_id(active_id_);
  out.standby_id(standby_id_);
  // The names for the bridge's log lines, only where known (the bridge checks them against the ids).
  for (const auto& [id, field] : {std::pair{active_id_, &out.active_name()}, std::pair{standby_id_, &out.standby_name()}})
    if (const std::string_view name = known_name(id); dds::ControllerNames::is_name_of(id, name))
      dds::copy_to_field(*field, name);
  out.effective_cycle(effective_cycle_);
  out.flags(state_ == msg::SYSTEM_ESTOP ? msg::ACTIVE_ESTOP : 0u);
  return true;
}

// ---- health -------------------------------------------------------------------------------------------

void SupervisorCore::update_topic_service(TopicService& s, const TopicLiveness& in, std::uint64_t now_ns) noexcept {
  if (deadline_misses_watched_) {
    if (in.deadline_missed_total > s.misses_total) s.last_miss_ns = now_ns;
    s.misses_total = in.deadline_missed_total;
  }
  s.losses_total = in.losses_total;
  const bool lost = (s.seen && seconds_between(s.last_seen_ns, now_ns) > settings_.lost_after_s) ||
                    (in.not_alive > 0 && in.alive == 0) || (s.seen && !in.matched);
  if (lost) {
    if (s.health != msg::HEALTH_LOST)
      spdlog::warn("{} lost (last sample {:.2f} s ago, writers alive {}, not alive {})", topic_service_name(s.id),
                   seconds_between(s.last_seen_ns, now_ns), in.alive, in.not_alive);
    s.health = msg::HEALTH_LOST;
    if (s.lost_since_ns == 0) s.lost_since_ns = now_ns;
    return;
  }
  if (s.health == msg::HEALTH_LOST) spdlog::info("{} is back", topic_service_name(s.id));
  s.lost_since_ns = 0;
  if (!s.seen) s.health = msg::HEALTH_UNKNOWN;
  else if (deadline_misses_watched_ && s.last_miss_ns != 0 &&
           seconds_between(s.last_miss_ns, now_ns) < settings_.deadline_window_s)
    s.health = msg::HEALTH_DEGRADED;
  else s.health = msg::HEALTH_OK;
}

void SupervisorCore::update_health(const HealthInputs& inputs, std::uint64_t now_ns) noexcept {
  update_topic_service(bridge_, inputs.motor_state, now_ns);
  update_topic_service(estimator_, inputs.tip_state, now_ns);
  if (plant_has_ground_truth_ || inputs.ground_truth.matched) {
    update_topic_service(plant_, inputs.ground_truth, now_ns);
  } else {
    // On the rig there is no ground truth: the drives are alive when the bridge relays them.
    const std::uint32_t id = plant_.id;
    plant_ = bridge_;
    plant_.id = id;
  }

  for (ControllerEntry& c : controllers_) {
    if (c.id == 0) continue;
    const std::uint64_t last = std::max(c.last_status_ns, c.last_cmd_ns);
    if (seconds_between(last, now_ns) > settings_.lost_after_s) {
      if (c.health != msg::HEALTH_LOST) {
        ++c.losses_total;
        spdlog::warn("controller {} lost: nothing for {:.2f} s", display_name(c.id), seconds_between(last, now_ns));
      }
      c.health = msg::HEALTH_LOST;
    } else if (c.pinned) {
      c.health = msg::HEALTH_SATURATED;
    } else if ((c.last_gap_ns != 0 && seconds_between(c.last_gap_ns, now_ns) < settings_.deadline_window_s) ||
               c.lifecycle == msg::LIFECYCLE_ERROR) {
      c.health = msg::HEALTH_DEGRADED;
    } else {
      c.health = msg::HEALTH_OK;
    }
  }

  if (!pending_.active && state_ != msg::SYSTEM_ESTOP) {
    if (auto_assign_ && active_id_ == 0 && have_bridge_state_) {
      // The controller the bridge applies (a restarted supervisor), once its status is in; it is waited
      // for controller_alive_s after the bridge's first state. Else the first controller seen.
      const bool applied_alive = last_applied_id_ != 0 && controller_alive(last_applied_id_, now_ns);
      const bool wait_for_applied = last_applied_id_ != 0 && !applied_alive &&
                                    seconds_between(bridge_first_seen_ns_, now_ns) < settings_.controller_alive_s;
      const std::uint32_t applied = applied_alive ? last_applied_id_ : 0;
      if (const std::uint32_t id = wait_for_applied ? 0 : applied != 0 ? applied : pick_standby(standby_id_, 0, now_ns);
          id != 0) {
        set_decision(id, standby_id_, 0);
        set_event(fmt::format("{} active ({})", display_name(id),
                              applied != 0 ? "the motor bridge applies it" : "first controller seen"));
      }
    }
    if (active_id_ != 0) {
      const ControllerEntry* standby = find_controller(standby_id_);
      const bool standby_lost = standby != nullptr && standby->health == msg::HEALTH_LOST;
      if (standby_id_ == 0 || standby_lost) {
        const std::uint32_t candidate = pick_standby(active_id_, standby_id_, now_ns);
        if (candidate != 0 || standby_lost) set_decision(active_id_, candidate, effective_cycle_);
      }
    }
  }

  if (trajectory_active()) {
    for (const TopicService* s : {&bridge_, &estimator_}) {
      if (s->lost_since_ns != 0 && seconds_between(s->lost_since_ns, now_ns) >= settings_.fault_after_lost_s) {
        enter_fault(fmt::format("the {} is lost for {:.1f} s", s == &bridge_ ? "motor bridge" : "estimator",
                                seconds_between(s->lost_since_ns, now_ns)));
        break;
      }
    }
  }
}

void SupervisorCore::fill_status(msg::SystemStatus& out) const noexcept {
  out.header().cycle(cycle_);
  out.state(state_);
  std::uint32_t n = 0;
  const std::array<char, 32> no_name{};
  auto put = [&](std::uint32_t id, std::uint32_t health, std::uint64_t misses, std::uint64_t losses, std::uint64_t seen,
                 const std::array<char, 32>& name) {
    if (n >= msg::MAX_SERVICES) return;
    msg::ServiceHealth& h = out.services()[n++];
    h.service_id(id);
    h.health(health);
    h.deadline_misses_total(misses);
    h.liveliness_losses_total(losses);
    h.last_seen_ns(seen);
    h.name(name);
  };
  for (const TopicService* s : {&plant_, &bridge_, &estimator_})
    put(s->id, s->health, s->misses_total, s->losses_total, s->last_seen_ns, no_name);
  std::uint64_t inputs_rejected = 0;
  for (const ControllerEntry& c : controllers_) {
    if (c.id == 0) continue;
    // The name travels here so that a client need not subscribe to cdcr/controller_status: a
    // short-lived reader of a control-side writer is the trigger of a Fast DDS 2.9.1 deadlock
    // (issue 14; docs/security.md).
    put(c.id, c.health, c.gaps_total, c.losses_total, std::max(c.last_status_ns, c.last_cmd_ns), c.name);
    inputs_rejected += c.invalid_inputs_total;
  }
  for (std::uint32_t i = n; i < msg::MAX_SERVICES; ++i) out.services()[i] = msg::ServiceHealth{};
  out.service_count(n);
  out.active_controller_id(active_id_);
  out.standby_controller_id(standby_id_);
  out.trajectory_id(reference_id_);
  out.faults_total(faults_total_);
  out.estops_total(estops_total_);
  out.switches_total(switches_total_);
  out.requests_total(requests_total_);
  out.segment(segment_);
  out.cycle(cycle_);
  out.trajectory_time_s(trajectory_time_s_);
  out.fallbacks_total(fallbacks_total_);
  out.rejected_requests_total(rejected_requests_total_);
  out.bridge_commands_rejected_total(bridge_commands_rejected_total_);
  out.controller_inputs_rejected_total(inputs_rejected);
  out.last_event(last_event_);
}

}  // namespace cdcr::supervisor
