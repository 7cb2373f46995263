#pragma once
/// @file
/// The plant's side of the lockstep protocol (docs/services.md, "Lockstep") without DDS: who is a
/// member, when the run may start, when cycle k is acknowledged by every member, who is dropped.

#include <array>
#include <cstdint>
#include <vector>

namespace cdcr::plant_service {

/// Controllers' ids have the top bit set (dds::controller_id_of); service ids never do.
inline constexpr std::uint32_t kControllerIdBit = 0x80000000u;

/// Membership by hello (step 0) and ack on sim/step_ack. Real-time safe after construction
/// (fixed table of kMaxMembers; further services are counted in members_overflow_total and ignored).
class LockstepGate {
 public:
  static constexpr int kMaxMembers = 32;

  struct Member {
    std::uint32_t id = 0;
    bool active = false;
    std::uint64_t last_step = 0;       ///< highest step acknowledged since (re)joining
    std::uint64_t last_seen_ns = 0;    ///< last hello or ack
    std::uint64_t expected_from = 0;   ///< first cycle this member's ack is waited for
  };

  /// `required`: ids that must have said hello before cycle 1, plus `min_controllers` controller ids.
  LockstepGate(std::vector<std::uint32_t> required, int min_controllers, std::uint64_t ack_timeout_ns);

  /// A StepAck (step 0: hello) of `id` at `now_ns`. A non-member joins and is expected from the cycle
  /// after next; a member that acknowledged steps before and says hello again has restarted: it
  /// rejoins the same way.
  void on_ack(std::uint32_t id, std::uint64_t step, std::uint64_t now_ns) noexcept;
  /// Every required id and at least min_controllers controllers are members.
  bool can_start() const noexcept;
  /// Cycle k was published at now_ns (cycles count 1, 2, ...).
  void begin_cycle(std::uint64_t k, std::uint64_t now_ns) noexcept;
  /// Every member expected in the current cycle acknowledged it.
  bool acks_complete() const noexcept;
  /// Drops every member that owes the current cycle's ack and was silent for the ack timeout (counted
  /// from its last message or the cycle's start, whichever is later). Returns how many it dropped;
  /// their ids are in dropped() until the next call.
  int drop_silent(std::uint64_t now_ns) noexcept;
  /// The ack timeout passed since the current cycle began.
  bool cycle_timed_out(std::uint64_t now_ns) const noexcept {
    return now_ns > cycle_start_ns_ && now_ns - cycle_start_ns_ > ack_timeout_ns_;
  }
  std::uint64_t cycle_start_ns() const noexcept { return cycle_start_ns_; }
  std::uint64_t ack_timeout_ns() const noexcept { return ack_timeout_ns_; }
  bool is_member(std::uint32_t id) const noexcept;
  /// Member `id` must acknowledge the current cycle (joined early enough).
  bool expected_now(std::uint32_t id) const noexcept;

  std::uint64_t cycle() const noexcept { return cycle_; }
  std::uint64_t joins_total() const noexcept { return joins_total_; }
  std::uint64_t drops_total() const noexcept { return drops_total_; }
  std::uint64_t members_overflow_total() const noexcept { return overflow_total_; }
  const std::array<Member, kMaxMembers>& members() const noexcept { return members_; }
  const std::array<std::uint32_t, kMaxMembers>& dropped() const noexcept { return dropped_; }
  const std::vector<std::uint32_t>& required() const noexcept { return required_; }

 private:
  Member* find(std::uint32_t id) noexcept;
  const Member* find(std::uint32_t id) const noexcept;
  bool owes_ack(const Member& m) const noexcept;

  std::vector<std::uint32_t> required_;
  int min_controllers_;
  std::uint64_t ack_timeout_ns_;
  std::array<Member, kMaxMembers> members_{};
  std::array<std::uint32_t, kMaxMembers> dropped_{};
  int member_count_ = 0;
  std::uint64_t cycle_ = 0;           // 0: not started
  std::uint64_t cycle_start_ns_ = 0;
  std::uint64_t joins_total_ = 0;
  std::uint64_t drops_total_ = 0;
  std::uint64_t overflow_total_ = 0;
};

}  // namespace cdcr::plant_service
