#pragma once
/// @file
/// Rate-limited logging for loop paths: a 1 kHz loop must not flood the log, and what it hides is
/// counted. Real-time safe (no allocation, no lock).

#include <cstdint>

namespace cdcr {

/// "Log at most once per period" for loop paths: the caller logs when should_log() is true and
/// reports how many were suppressed since.
class RateLimit {
 public:
  explicit RateLimit(std::uint64_t period_ns = 1'000'000'000) noexcept : period_ns_(period_ns) {}
  /// True at most once per period (the suppressed calls are counted, see suppressed_total()).
  bool allow(std::uint64_t now_ns) noexcept {
    std::uint64_t ignored = 0;
    return should_log(now_ns, ignored);
  }
  /// Calls that returned false, since construction.
  std::uint64_t suppressed_total() const noexcept { return suppressed_total_; }
  /// True at most once per period; `suppressed` is how many calls returned false since the last true.
  bool should_log(std::uint64_t now_ns, std::uint64_t& suppressed) noexcept {
    if (logged_any_ && now_ns - last_ns_ < period_ns_) {
      ++suppressed_;
      ++suppressed_total_;
      return false;
    }
    suppressed = suppressed_;
    suppressed_ = 0;
    last_ns_ = now_ns;
    logged_any_ = true;
    return true;
  }

 private:
  std::uint64_t period_ns_;
  std::uint64_t last_ns_ = 0;
  std::uint64_t suppressed_ = 0;
  std::uint64_t suppressed_total_ = 0;
  bool logged_any_ = false;
};

}  // namespace cdcr
