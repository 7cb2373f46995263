#pragma once
/// @file
/// The input rule of docs/services.md ("Cycles") without DDS: a service computes cycle k once it holds
/// every input of cycle k, and gives up on k when an input of a newer cycle arrives or (lockstep) when
/// input_timeout_s passed since k's first input. Used by cdcr-imu-estimator and cdcr-controller.
/// (Header-only and DDS-free so the cycle logic is unit tested.)

#include <cstdint>

namespace cdcr::dds {

/// Tracks which of N inputs of the pending cycle arrived. The caller keeps the samples: it asks
/// offer() before overwriting its slot, so a give-up can still use the older cycle's samples.
template <int N>
class CycleJoin {
  static_assert(N > 0 && N < 32);

 public:
  static constexpr std::uint32_t kAllInputs = (1u << N) - 1u;

  /// What the caller must do with an input sample before store().
  enum class Offer : std::uint8_t {
    kStore = 0,      ///< same cycle as the pending one, or nothing pending: store it
    kGiveUpFirst,    ///< a newer cycle: emit the pending cycle with mask() (incomplete), clear(), then store
    kLate,           ///< a cycle already emitted (or older than the pending one): drop and count it
  };

  Offer offer(std::uint64_t cycle) const noexcept {
    // Cycle 1 again: the plant restarted. Start over rather than drop every sample from now on.
    if (cycle == 1 && ((emitted_any_ && last_emitted_ > 1) || (mask_ != 0 && cycle_ > 1)))
      return mask_ != 0 ? Offer::kGiveUpFirst : Offer::kStore;
    if (emitted_any_ && cycle <= last_emitted_) return Offer::kLate;
    if (mask_ == 0) return Offer::kStore;
    if (cycle < cycle_) return Offer::kLate;
    return cycle == cycle_ ? Offer::kStore : Offer::kGiveUpFirst;
  }
  /// Records input `index` of `cycle` (after offer() said kStore, or after the give-up was emitted).
  void store(int index, std::uint64_t cycle, std::uint64_t now_ns) noexcept {
    if (mask_ == 0) {
      if (emitted_any_ && cycle <= last_emitted_) emitted_any_ = false;  // restart (see offer())
      cycle_ = cycle;
      first_ns_ = now_ns;
    }
    mask_ |= 1u << index;
    heard(index);
  }
  bool pending() const noexcept { return mask_ != 0; }
  /// Every input of the pending cycle is in, a silent one (set_silent_after) aside.
  bool complete() const noexcept { return mask_ != 0 && (mask_ | silent_) == kAllInputs; }
  /// Lockstep: an input missing from `cycles` emitted cycles in a row is silent (its writer died; a
  /// lockstep member waits input_timeout_s for it every cycle otherwise, and the loop crawls at a few
  /// cycles a second): complete() stops waiting for it until it is heard again. 0: never silent.
  void set_silent_after(std::uint32_t cycles) noexcept { silent_after_ = cycles; }
  /// A sample of input `index` arrived, one too late to store included: it is no longer silent.
  void heard(int index) noexcept {
    silent_ &= ~(1u << index);
    missed_[index] = 0;
  }
  /// The inputs complete() does not wait for (a bit mask).
  std::uint32_t silent() const noexcept { return silent_; }
  bool has(int index) const noexcept { return (mask_ & (1u << index)) != 0; }
  std::uint32_t mask() const noexcept { return mask_; }
  /// True when a cycle is pending and every input it still lacks is in `inputs` (a bit mask). A
  /// service that waits only on the inputs which complete a cycle uses it to poll for the others.
  bool lacks_only(std::uint32_t inputs) const noexcept {
    const std::uint32_t lacking = kAllInputs & ~mask_;
    return mask_ != 0 && lacking != 0 && (lacking & ~inputs) == 0;
  }
  std::uint64_t cycle() const noexcept { return cycle_; }
  /// True when a pending cycle has waited longer than timeout_ns since its first input.
  bool timed_out(std::uint64_t now_ns, std::uint64_t timeout_ns) const noexcept {
    return mask_ != 0 && now_ns - first_ns_ > timeout_ns;
  }
  /// Wall time left before the pending cycle times out (timeout_ns when nothing is pending).
  std::uint64_t time_left_ns(std::uint64_t now_ns, std::uint64_t timeout_ns) const noexcept {
    if (mask_ == 0) return timeout_ns;
    const std::uint64_t waited = now_ns - first_ns_;
    return waited >= timeout_ns ? 0 : timeout_ns - waited;
  }
  /// Forgets the pending cycle (not emitted) and the last emitted one: after a CycleGuard
  /// re-synchronised an input (cycle_guard.hpp), the cycles it now trusts may be below them.
  void resync() noexcept {
    mask_ = 0;
    emitted_any_ = false;
  }
  /// The pending cycle was emitted (complete or given up): later samples of it are late.
  void clear() noexcept {
    if (mask_ != 0) {
      last_emitted_ = cycle_;
      emitted_any_ = true;
      for (int i = 0; i < N && silent_after_ > 0; ++i)
        if (!has(i) && ++missed_[i] >= silent_after_) silent_ |= 1u << i;
    }
    mask_ = 0;
  }

 private:
  std::uint32_t mask_ = 0;
  std::uint64_t cycle_ = 0;
  std::uint64_t first_ns_ = 0;
  std::uint64_t last_emitted_ = 0;
  bool emitted_any_ = false;
  std::uint32_t silent_after_ = 0;
  std::uint32_t silent_ = 0;
  std::uint32_t missed_[N] = {};   // emitted cycles in a row without the input
};

}  // namespace cdcr::dds

