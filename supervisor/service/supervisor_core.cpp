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

// ---- other inputs -------------------------------------------------------------------------------------

void SupervisorCore::on_tip_state(const msg::TipState& sample, std::uint64_t now_ns) noexcept {
  estimator_.seen = true;
  estimator_.last_seen_ns = now_ns;
  last_tip_ns_ = now_ns;
  const Vec3 p = vec3(sample.p_WT_m());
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
