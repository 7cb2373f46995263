#include "motor_bridge/bridge_logic.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

namespace cdcr::bridge {

BridgeLogic::BridgeLogic(const BridgeParams& params) noexcept : params_(params) {
  // Start settled at the pretension: the failsafe began "infinitely long ago".
  failsafe_active_ = true;
  failsafe_start_t_s_ = -std::numeric_limits<double>::infinity();
  failsafe_from_N_.fill(params_.pretension_N);
  last_tension_N_.fill(params_.pretension_N);
  out_.tension_N = last_tension_N_;
  out_.torque_Nm = torque_of(out_.tension_N, out_.clamped_mask);
  out_.clamped_mask = 0;
  out_.mode = Mode::kFailsafePretension;
}

bool BridgeLogic::valid(const CableCommand& cmd) const noexcept {
  if (!cmd.other_fields_finite) return false;
  for (const double f : cmd.task_force_N)
    if (!std::isfinite(f)) return false;
  for (const double t : cmd.tension_N)
    if (!std::isfinite(t) || t < 0.0 || t > params_.max_tension_N) return false;
  return true;
}

bool BridgeLogic::applicable(const CableCommand& cmd) noexcept {
  return cmd.update_status == kUpdateOk || cmd.update_status == kUpdateTensionSaturated;
}

bool BridgeLogic::known_id(std::uint32_t id) const noexcept {
  if (id == 0) return false;
  if (id == out_.applied_controller_id || id == current_.active_id || id == current_.standby_id) return true;
  return has_pending_ && (id == pending_.active_id || id == pending_.standby_id);
}

void BridgeLogic::set_decision(const Decision& decision) noexcept {
  estop_ = decision.estop;   // acts at once, whatever the effective cycle says
  if (decision.effective_cycle <= out_.cycle + 1) {
    current_ = decision;
    has_pending_ = false;
    decision_overridden_ = false;
  } else {
    pending_ = decision;     // a newer pending decision replaces an older one
    has_pending_ = true;
  }
}

void BridgeLogic::restart() noexcept {
  Decision decision = has_pending_ ? pending_ : current_;
  decision.effective_cycle = 0;   // counted in the old plant's cycles
  const BridgeCounters counters = counters_;
  const bool estop = estop_;
  *this = BridgeLogic(params_);
  counters_ = counters;
  current_ = decision;
  estop_ = estop;
}

Decision BridgeLogic::decision_for(std::uint64_t k) const noexcept {
  return has_pending_ && k >= pending_.effective_cycle ? pending_ : current_;
}

void BridgeLogic::promote(std::uint64_t k) noexcept {
  if (has_pending_ && k >= pending_.effective_cycle) {
    current_ = pending_;
    has_pending_ = false;
    decision_overridden_ = false;
  }
}

Offer BridgeLogic::offer(const CableCommand& cmd) noexcept {
  if (!valid(cmd)) {
    ++counters_.commands_rejected_total;
    return Offer::kRejected;
  }
  if (!known_id(cmd.controller_id)) {
    ++counters_.commands_ignored_total;
    return Offer::kIgnored;
  }
  // A command of a cycle already completed is late. Wall clock: still kept when it may stand in for
  // the next cycle's (command_max_age_cycles), as the newest one of its controller.
  const bool late = cmd.cycle <= out_.cycle;
  if (late) {
    ++counters_.stale_commands_total;
    if (cmd.cycle + static_cast<std::uint64_t>(params_.command_max_age_cycles) <= out_.cycle) return Offer::kStale;
  }
  // Where it goes: its own (controller, cycle) slot (the newest arrival for a cycle wins), a free
  // one, one no cycle can use any more, else the one of the farthest cycle if this one is nearer.
  const auto max_age = static_cast<std::uint64_t>(params_.command_max_age_cycles);
  const auto useless = [&](const Slot& s) {
    return !s.used || s.cmd.cycle + max_age <= out_.cycle || !known_id(s.cmd.controller_id);
  };
  Slot* target = nullptr;
  for (Slot& s : slots_)
    if (s.used && s.cmd.controller_id == cmd.controller_id && s.cmd.cycle == cmd.cycle) target = &s;
  if (target == nullptr)
    for (Slot& s : slots_)
      if (useless(s)) {
        target = &s;
        break;
      }
  if (target == nullptr) {
    Slot* farthest = &slots_[0];
    for (Slot& s : slots_)
      if (s.cmd.cycle > farthest->cmd.cycle) farthest = &s;
    ++counters_.commands_dropped_full_total;   // this one or the farthest
    if (farthest->cmd.cycle <= cmd.cycle) return Offer::kDropped;
    target = farthest;
  }
  target->used = true;
  target->cmd = cmd;
  return late ? Offer::kStale : Offer::kStored;
}

const CableCommand* BridgeLogic::command_of(std::uint32_t id, std::uint64_t k) const noexcept {
  if (id == 0) return nullptr;
  for (const Slot& s : slots_)
    if (s.used && s.cmd.controller_id == id && s.cmd.cycle == k) return &s.cmd;
  return nullptr;
}

const CableCommand* BridgeLogic::recent_command_of(std::uint32_t id, std::uint64_t k, int max_age) const noexcept {
  if (id == 0) return nullptr;
  const CableCommand* best = nullptr;
  for (const Slot& s : slots_) {
    if (!s.used || s.cmd.controller_id != id || s.cmd.cycle > k) continue;
    if (s.cmd.cycle + static_cast<std::uint64_t>(max_age) < k) continue;
    if (best == nullptr || s.cmd.cycle > best->cycle) best = &s.cmd;
  }
  return best;
}

bool BridgeLogic::ready(std::uint64_t k) const noexcept {
  if (estop_) return true;
  const Decision d = decision_for(k);
  const bool promoted = has_pending_ && k >= pending_.effective_cycle;
  const bool overridden = decision_overridden_ && !promoted;
  const std::uint32_t applied = out_.applied_controller_id;
  const std::uint32_t candidate = !overridden && d.active_id != applied ? d.active_id : 0;
  const CableCommand* b = command_of(candidate, k);
  if (b != nullptr && applicable(*b) && b->role == kRoleActive) return true;   // the switch happens now
  if (candidate != 0 && b == nullptr) return false;
  return applied == 0 || command_of(applied, k) != nullptr;
}

void BridgeLogic::apply(const CableCommand& cmd) noexcept {
  out_.tension_N = cmd.tension_N;
  const double step = params_.max_tension_step_N;
  if (step > 0.0)
    for (int c = 0; c < kCables; ++c) {
      const double limited = std::clamp(cmd.tension_N[c], last_tension_N_[c] - step, last_tension_N_[c] + step);
      if (limited != cmd.tension_N[c]) {
        ++counters_.tension_step_clamps_total;
        out_.limited_mask |= 1u << c;
      }
      out_.tension_N[c] = limited;
    }
  out_.task_force_N = cmd.task_force_N;
  out_.applied_cycle = cmd.cycle;
  out_.source_controller_id = cmd.controller_id;
  out_.origin_stamp_ns = cmd.origin_stamp_ns;
  out_.mode = Mode::kApplying;
  ++counters_.commands_applied_total;
  failsafe_active_ = false;
}

void BridgeLogic::set_motor_feedback(const Cable4& angle_rad, const Cable4& speed_radps) noexcept {
  have_feedback_ = true;
  for (int c = 0; c < kCables; ++c)
    have_feedback_ = have_feedback_ && std::isfinite(angle_rad[c]) && std::isfinite(speed_radps[c]);
  if (have_feedback_) {
    angle_rad_ = angle_rad;
    speed_radps_ = speed_radps;
  }
}

Cable4 BridgeLogic::held_tension_N(double fraction) const noexcept {
  Cable4 t{};
  for (int c = 0; c < kCables; ++c)
    t[c] = failsafe_from_N_[c] + (params_.pretension_N - failsafe_from_N_[c]) * fraction;
  if (!hold_angles_ || !have_feedback_) return t;
  for (int c = 0; c < kCables; ++c) {
    // Cable length = rest - spool radius x angle: paying out past the set point (a longer cable,
    // speed < 0) is pulled back in, winding in is let go.
    const double paid_out_m = params_.spool_radius_m * (set_point_rad_[c] - angle_rad_[c]);
    const double paying_out_mps = -params_.spool_radius_m * speed_radps_[c];
    // Bounded: a set point far from the pose (a cable that slipped, a drive that lost its zero)
    // must not pull a cable to the tensions that break the robot.
    const double raw_N = params_.failsafe_stiffness_N_per_m * paid_out_m + params_.failsafe_damping_N_s_per_m * paying_out_mps;
    // Finite inputs can still overflow (a forged reading of 1e304 rad): no spring rather than a NaN.
    const double spring_N = std::isfinite(raw_N) ? std::clamp(raw_N, -params_.failsafe_max_spring_N,
                                                              params_.failsafe_max_spring_N)
                                                 : 0.0;
    t[c] = std::clamp(t[c] + spring_N, 0.0, params_.max_tension_N);
  }
  return t;
}

void BridgeLogic::follow_pose(double t_s) noexcept {
  // The set point walks towards the pose at failsafe_relax_mps of cable: the robot goes where the
  // ramping tensions take it, no faster, and the spring never stores more than it holds.
  const double dt_s = std::isfinite(t_s) && t_s > set_point_t_s_ ? t_s - set_point_t_s_ : 0.0;
  const double step_rad = params_.failsafe_relax_mps / params_.spool_radius_m * dt_s;
  for (int c = 0; c < kCables; ++c)
    set_point_rad_[c] += std::clamp(angle_rad_[c] - set_point_rad_[c], -step_rad, step_rad);
  if (dt_s > 0.0) set_point_t_s_ = t_s;   // finite: only finite times are stored (failsafe())
}

void BridgeLogic::failsafe(double t_s) noexcept {
  out_.source_controller_id = 0;
  out_.origin_stamp_ns = 0;
  if (!failsafe_active_) {
    failsafe_active_ = true;
    failsafe_start_t_s_ = t_s;
    failsafe_from_N_ = last_tension_N_;
    hold_angles_ = have_feedback_;
    set_point_rad_ = angle_rad_;
  }
  // A non-finite plant time must not make a NaN tension: treat it as "just started holding".
  const double elapsed_s = std::isfinite(t_s) ? t_s - failsafe_start_t_s_ : 0.0;
  if (elapsed_s < params_.failsafe_hold_s) {
    if (std::isfinite(t_s)) set_point_t_s_ = t_s;   // a NaN would freeze the set point for good
    out_.tension_N = held_tension_N(0.0);
    out_.mode = Mode::kFailsafeHold;
    return;
  }
  const double fraction =
      params_.failsafe_ramp_s > 0.0 ? std::min(1.0, (elapsed_s - params_.failsafe_hold_s) / params_.failsafe_ramp_s) : 1.0;
  // The tensions ramp to the pretension; the set point keeps following the pose after the ramp,
  // until the robot is where the pretension takes it (without feedback: the pretension alone).
  follow_pose(t_s);
  out_.tension_N = held_tension_N(std::min(fraction, 1.0));
  out_.mode = fraction >= 1.0 ? Mode::kFailsafePretension : Mode::kFailsafeRamp;
}

Cable4 BridgeLogic::torque_of(const Cable4& tension_N, std::uint32_t& clamped_mask) const noexcept {
  const double torque_per_newton = params_.spool_radius_m / params_.motor_efficiency;
  Cable4 torque{};
  for (int c = 0; c < kCables; ++c) {
    double t = tension_N[c] * torque_per_newton;
    if (!std::isfinite(t)) {   // cannot happen with validated inputs; never let one through
      t = 0.0;
      clamped_mask |= 1u << c;
    } else if (std::abs(t) > params_.torque_limit_Nm) {
      t = std::copysign(params_.torque_limit_Nm, t);
      clamped_mask |= 1u << c;
    }
    torque[c] = t;
  }
  return torque;
}

const CycleOutput& BridgeLogic::complete(std::uint64_t k, double t_s) noexcept {
  promote(k);
  out_.cycle = k;
  out_.fell_back = false;
  out_.switched = false;
  out_.clamped_mask = 0;
  out_.limited_mask = 0;

  const std::uint32_t applied = out_.applied_controller_id;
  const CableCommand* a = recent_command_of(applied, k, params_.command_max_age_cycles);
  if (a != nullptr && a->cycle != k) ++counters_.stale_applied_total;
  const Decision& d = current_;
  const std::uint32_t candidate = !decision_overridden_ && d.active_id != applied ? d.active_id : 0;
  const CableCommand* b = command_of(candidate, k);

  if (estop_) {
    out_.tension_N.fill(0.0);
    out_.mode = Mode::kEstop;
    out_.source_controller_id = 0;
    out_.origin_stamp_ns = 0;
    ++counters_.estop_cycles_total;
    failsafe_active_ = false;   // once cleared without commands: hold zero, then ramp to pretension
    liveliness_lost_pending_ = false;
  } else if (b != nullptr && applicable(*b) && b->role == kRoleActive) {
    // The switch (or the first activation): the named controller took over at or after effective_cycle.
    if (applied != 0) {
      ++counters_.switches_total;
      out_.switched = true;
    }
    out_.applied_controller_id = candidate;
    awaiting_takeover_ = false;
    missing_cycles_ = 0;
    liveliness_lost_pending_ = false;
    apply(*b);
  } else {
    if (candidate != 0 && applied != 0) ++counters_.late_handovers_total;
    if (a != nullptr) {
      missing_cycles_ = 0;
      liveliness_lost_pending_ = false;   // the lost writer was someone else's
      if (applicable(*a) && (!awaiting_takeover_ || a->role == kRoleActive)) {
        awaiting_takeover_ = false;
        apply(*a);
      } else {
        if (!applicable(*a)) ++counters_.not_applicable_total;
        ++counters_.cycles_without_command_total;
        failsafe(t_s);
      }
    } else if (applied != 0) {
      ++missing_cycles_;
      ++counters_.cycles_without_command_total;
      ++counters_.commands_missing_total;
      const bool lost = missing_cycles_ >= params_.fallback_after_cycles || liveliness_lost_pending_;
      const std::uint32_t standby = d.standby_id != applied ? d.standby_id : 0;
      const CableCommand* s = command_of(standby, k);
      bool took_over = false;
      if (lost && s != nullptr) {
        out_.applied_controller_id = standby;
        ++counters_.fallbacks_total;
        out_.fell_back = true;
        awaiting_takeover_ = true;
        missing_cycles_ = 0;
        liveliness_lost_pending_ = false;
        decision_overridden_ = true;
        if (applicable(*s) && s->role == kRoleActive) {   // it already considers itself active
          awaiting_takeover_ = false;
          apply(*s);
          took_over = true;
        }
      }
      if (!took_over) failsafe(t_s);
    } else {
      liveliness_lost_pending_ = false;
      failsafe(t_s);
    }
  }

  const double spread = params_.max_tension_spread_N;
  if (spread > 0.0 && out_.mode != Mode::kEstop) {
    const double ceiling_N = *std::min_element(out_.tension_N.begin(), out_.tension_N.end()) + spread;
    for (int c = 0; c < kCables; ++c)
      if (out_.tension_N[c] > ceiling_N) {
        out_.tension_N[c] = ceiling_N;
        out_.limited_mask |= 1u << c;
        ++counters_.tension_spread_clamps_total;
      }
  }
  last_tension_N_ = out_.tension_N;
  out_.torque_Nm = torque_of(out_.tension_N, out_.clamped_mask);
  counters_.torque_clamps_total += static_cast<std::uint64_t>(std::popcount(out_.clamped_mask));
  return out_;
}

}  // namespace cdcr::bridge
