#pragma once
/// @file
/// The project's one clock for loop timing, stamps and rate limits.

#include <chrono>
#include <cstdint>

namespace cdcr {

/// CLOCK_MONOTONIC in nanoseconds: the clock of SampleHeader.stamp_ns (comparable across the
/// processes of one host). Real-time safe.
inline std::uint64_t monotonic_ns() noexcept {
  static_assert(std::chrono::steady_clock::is_steady);
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

}  // namespace cdcr
