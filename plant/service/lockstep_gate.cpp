#include "plant/service/lockstep_gate.hpp"

#include <algorithm>

namespace cdcr::plant_service {

LockstepGate::LockstepGate(std::vector<std::uint32_t> required, int min_controllers, std::uint64_t ack_timeout_ns)
    : required_(std::move(required)), min_controllers_(min_controllers), ack_timeout_ns_(ack_timeout_ns) {}

LockstepGate::Member* LockstepGate::find(std::uint32_t id) noexcept {
  for (int i = 0; i < member_count_; ++i)
    if (members_[i].id == id) return &members_[i];
  return nullptr;
}

const LockstepGate::Member* LockstepGate::find(std::uint32_t id) const noexcept {
  for (int i = 0; i < member_count_; ++i)
    if (members_[i].id == id) return &members_[i];
  return nullptr;
}

void LockstepGate::on_ack(std::uint32_t id, std::uint64_t step, std::uint64_t now_ns) noexcept {
  Member* m = find(id);
  if (m == nullptr) {
    if (member_count_ == kMaxMembers) {
      ++overflow_total_;
      return;
    }
    m = &members_[member_count_++];
    m->id = id;
  }
  const bool restarted = m->active && step == 0 && m->last_step > 0;
  if (!m->active || restarted) {
    m->active = true;
    m->last_step = 0;
    // Before cycle 1 every member is expected from cycle 1; later, from the cycle after next, so a
    // joiner is never waited for on a cycle whose inputs it may have missed.
    m->expected_from = cycle_ == 0 ? 1 : cycle_ + 2;
    ++joins_total_;
  }
  m->last_step = std::max(m->last_step, step);
  m->last_seen_ns = now_ns;
}

bool LockstepGate::is_member(std::uint32_t id) const noexcept {
  const Member* m = find(id);
  return m != nullptr && m->active;
}

bool LockstepGate::expected_now(std::uint32_t id) const noexcept {
  const Member* m = find(id);
  return m != nullptr && m->active && m->expected_from <= cycle_;
}

bool LockstepGate::can_start() const noexcept {
  for (const std::uint32_t id : required_)
    if (!is_member(id)) return false;
  int controllers = 0;
  for (int i = 0; i < member_count_; ++i)
    if (members_[i].active && (members_[i].id & kControllerIdBit) != 0) ++controllers;
  return controllers >= min_controllers_;
}

void LockstepGate::begin_cycle(std::uint64_t k, std::uint64_t now_ns) noexcept {
  cycle_ = k;
  cycle_start_ns_ = now_ns;
}

bool LockstepGate::owes_ack(const Member& m) const noexcept {
  return m.active && m.expected_from <= cycle_ && m.last_step < cycle_;
}

bool LockstepGate::acks_complete() const noexcept {
  for (int i = 0; i < member_count_; ++i)
    if (owes_ack(members_[i])) return false;
  return true;
}

int LockstepGate::drop_silent(std::uint64_t now_ns) noexcept {
  int n = 0;
  for (int i = 0; i < member_count_; ++i) {
    Member& m = members_[i];
    if (!owes_ack(m)) continue;
    const std::uint64_t since = std::max(m.last_seen_ns, cycle_start_ns_);
    if (since >= now_ns || now_ns - since <= ack_timeout_ns_) continue;
    m.active = false;
    ++drops_total_;
    dropped_[n++] = m.id;
  }
  return n;
}

}  // namespace cdcr::plant_service
