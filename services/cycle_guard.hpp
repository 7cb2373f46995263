#pragma once
/// @file
/// The one rule for a cycle number received from another process (docs/services.md, "Cycles"). A
/// sample's header.cycle is untrusted input: one forged or stale sample must not move a service's
/// notion of "the current cycle" anywhere it likes. Before this rule, one reference with cycle 1e15
/// made both controllers drop every later input, and one forged motor_raw made the bridge ignore the
/// real plant.
///
/// Relative to the newest trusted cycle t, a sample of cycle k is trusted when t < k <= t + lead. A
/// sample further ahead is rejected; one at or behind t is old. A source that really restarted, or a
/// trusted cycle that was itself forged, shows as a run of consecutive cycles the rule rejects: after
/// kResyncRun of them the guard trusts that run (re-synchronised, counted). The first sample is
/// trusted as it is. Cycle 1 is always trusted: it is a restarted plant, and the services start over
/// from it. DDS-free and real-time safe (admit_logged logs, rate-limited).

#include <cstdint>
#include <string_view>

#include <spdlog/spdlog.h>

#include "services/cycle_join.hpp"
#include "config/rate_limit.hpp"

namespace cdcr::dds {

class CycleGuard {
 public:
  /// 0.1 s at 1 kHz: more than any legitimate gap (a stalled process, lost samples), far less than a
  /// forged jump.
  static constexpr std::uint64_t kMaxLeadCycles = 100;
  /// Consecutive rejected cycles that re-synchronise the guard: 20 ms at 1 kHz.
  static constexpr int kResyncRun = 20;

  enum class Verdict : std::uint8_t {
    kTrusted = 0,   ///< newer than the newest trusted cycle and within the lead (or the first one)
    kOld,           ///< not newer: a duplicate, a late or a replayed sample
    kAhead,         ///< more than kMaxLeadCycles ahead: rejected
    kResync,        ///< a restart (cycle 1) or the kResyncRun-th cycle of a consecutive run: trusted now
  };

  Verdict check(std::uint64_t cycle) noexcept {
    if (!have_) {
      have_ = true;
      newest_ = cycle;
      return Verdict::kTrusted;
    }
    // Within the lead of the newest cycle, or of the one before a restart at cycle 1 (a forged
    // cycle 1 then costs one sample, not a re-synchronisation).
    const bool after_newest = cycle > newest_ && cycle - newest_ <= kMaxLeadCycles;
    const bool after_restart = before_restart_ != 0 && cycle > before_restart_ && cycle - before_restart_ <= kMaxLeadCycles;
    if (after_newest || after_restart) {
      newest_ = cycle;
      run_ = 0;
      if (after_restart) before_restart_ = 0;
      return Verdict::kTrusted;
    }
    run_ = run_ > 0 && cycle == run_last_ + 1 ? run_ + 1 : 1;
    run_last_ = cycle;
    if (cycle == 1 || run_ >= kResyncRun) {
      before_restart_ = cycle == 1 ? newest_ : 0;
      newest_ = cycle;
      run_ = 0;
      ++resyncs_total_;
      return Verdict::kResync;
    }
    if (cycle > newest_) {
      ++ahead_total_;
      return Verdict::kAhead;
    }
    ++old_total_;
    return Verdict::kOld;
  }
  /// A new source (its writer changed): the next cycle is trusted as the first one was. Counters stay.
  void restart() noexcept {
    have_ = false;
    before_restart_ = 0;
    run_ = 0;
  }
  /// Trusted (kTrusted or kResync).
  static bool trusted(Verdict v) noexcept { return v == Verdict::kTrusted || v == Verdict::kResync; }

  bool has_newest() const noexcept { return have_; }
  std::uint64_t newest() const noexcept { return newest_; }
  std::uint64_t ahead_total() const noexcept { return ahead_total_; }
  std::uint64_t old_total() const noexcept { return old_total_; }
  std::uint64_t resyncs_total() const noexcept { return resyncs_total_; }

 private:
  bool have_ = false;
  std::uint64_t newest_ = 0;
  std::uint64_t before_restart_ = 0;   // the newest cycle before a restart at cycle 1 (0: none)
  int run_ = 0;
  std::uint64_t run_last_ = 0;
  std::uint64_t ahead_total_ = 0;
  std::uint64_t old_total_ = 0;
  std::uint64_t resyncs_total_ = 0;
};

/// One input sample of a CycleJoin through its guard: on kAhead the caller drops it (and counts it);
/// on a re-synchronisation (not a restart at cycle 1, which the join handles itself) the join
/// forgets its cycles first, so the newly trusted ones are not taken for late.
template <int N>
CycleGuard::Verdict admit(CycleGuard& guard, CycleJoin<N>& join, std::uint64_t cycle) noexcept {
  const CycleGuard::Verdict v = guard.check(cycle);
  if (v == CycleGuard::Verdict::kResync && cycle != 1) join.resync();
  return v;
}

/// admit() for a service's input: a dropped sample counted in `ahead_total`, a drop or a
/// re-synchronisation logged (rate-limited) with the input's name. True: offer the sample to the join.
template <int N>
bool admit_logged(CycleGuard& guard, CycleJoin<N>& join, std::uint64_t cycle, std::string_view input,
                  std::uint64_t& ahead_total, RateLimit& log, std::uint64_t now_ns) noexcept {
  const CycleGuard::Verdict v = admit(guard, join, cycle);
  if (v == CycleGuard::Verdict::kTrusted || v == CycleGuard::Verdict::kOld) return true;
  if (v == CycleGuard::Verdict::kAhead) ++ahead_total;
  std::uint64_t suppressed = 0;
  if (log.should_log(now_ns, suppressed))
    spdlog::warn("{} of cycle {}: {} ({} inputs too far ahead so far, {} more not logged)", input, cycle,
                 v == CycleGuard::Verdict::kAhead
                     ? "more than the allowed lead ahead of the newest cycle: dropped (forged or stale)"
                     : "a new run of cycles: re-synchronised to it",
                 ahead_total, suppressed);
  return v != CycleGuard::Verdict::kAhead;
}

}  // namespace cdcr::dds
