#pragma once
/// @file
/// How old the sample behind each applied torque command was: the loop's pipeline-delay contract,
/// counted where the command acts (the plant). DDS-free, real-time safe, unit tested.
///
/// The plant publishes the samples of cycle k with one stamp and then steps k with the newest torque
/// command it holds. A command carries the stamp of the IMU sample it was computed from
/// (header.origin_stamp_ns, docs/performance.md), so the plant finds that sample's cycle o among the
/// stamps it published and counts the step's age k - o: 0 when the whole chain made it within the
/// period (always, in lockstep), 1 or 2 when a stand-in (controller, bridge) or the plant itself
/// used an older one. Ages above `pipeline_delay_cycles` break the documented bound and are counted
/// apart. The stamp is only looked up, never trusted for anything else: an unknown or forged one is
/// counted as such.

#include <array>
#include <cstddef>
#include <cstdint>

namespace cdcr::plant_service {

struct CommandAgeCounters {
  static constexpr std::size_t kBuckets = 4;
  /// steps_by_age[a]: steps whose command came from the sample of cycle k - a (the last: a >= 3).
  std::array<std::uint64_t, kBuckets> steps_by_age{};
  std::uint64_t beyond_delay_total = 0;     ///< steps with age > pipeline_delay_cycles
  std::uint64_t failsafe_total = 0;         ///< steps on a command of the bridge's failsafe or e-stop
  std::uint64_t unknown_origin_total = 0;   ///< origin stamp not among the last kHistory cycles
  std::uint64_t without_command_total = 0;  ///< steps before the first command arrived (zero torque)
};

class CommandAge {
 public:
  /// Published cycles remembered: an origin older than this is "unknown" (and beyond any delay).
  static constexpr std::size_t kHistory = 64;

  explicit CommandAge(std::uint64_t pipeline_delay_cycles) noexcept : delay_(pipeline_delay_cycles) {}

  /// The samples of `cycle` went out with `stamp_ns`.
  void on_published(std::uint64_t cycle, std::uint64_t stamp_ns) noexcept {
    history_[next_] = {cycle, stamp_ns};
    next_ = (next_ + 1) % kHistory;
  }
  /// The cycle published with `stamp_ns` within the last kHistory cycles, else 0.
  std::uint64_t cycle_of(std::uint64_t stamp_ns) const noexcept {
    if (stamp_ns == 0) return 0;
    for (std::size_t i = 1; i <= kHistory; ++i) {   // newest first: the usual hit is within 1-3
      const Entry& e = history_[(next_ + kHistory - i) % kHistory];
      if (e.stamp_ns == stamp_ns) return e.cycle;
    }
    return 0;
  }
  /// Step `cycle` applies the newest command held: `have_command` false before the first one;
  /// `from_controller` false for a failsafe / e-stop command; `origin_stamp_ns` its origin.
  void on_step(std::uint64_t cycle, bool have_command, bool from_controller, std::uint64_t origin_stamp_ns) noexcept {
    if (!have_command) {
      ++counters_.without_command_total;
      return;
    }
    if (!from_controller) {
      ++counters_.failsafe_total;
      return;
    }
    const std::uint64_t origin = cycle_of(origin_stamp_ns);
    if (origin == 0 || origin > cycle) {
      ++counters_.unknown_origin_total;
      ++counters_.beyond_delay_total;
      return;
    }
    const std::uint64_t age = cycle - origin;
    ++counters_.steps_by_age[age < CommandAgeCounters::kBuckets ? age : CommandAgeCounters::kBuckets - 1];
    if (age > delay_) ++counters_.beyond_delay_total;
  }
  const CommandAgeCounters& counters() const noexcept { return counters_; }
  std::uint64_t pipeline_delay_cycles() const noexcept { return delay_; }

 private:
  struct Entry {
    std::uint64_t cycle = 0;
    std::uint64_t stamp_ns = 0;
  };
  std::uint64_t delay_;
  std::array<Entry, kHistory> history_{};
  std::size_t next_ = 0;
  CommandAgeCounters counters_{};
};

}  // namespace cdcr::plant_service
