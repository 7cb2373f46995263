#pragma once
/// @file
/// A WaitSet-based loop: blocks until a reader has data, a timeout passes, or a stop is requested.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string_view>
#include <utility>

#include "services/endpoint.hpp"

namespace cdcr::dds {

/// A service waits only on the inputs that complete its cycle (the last to arrive along the chain)
/// and takes the others when it wakes, one wake-up a cycle instead of one a sample. When such an
/// input is the one still missing (it came late), the service polls at this period for it.
inline constexpr std::chrono::microseconds kUnwatchedInputPoll{200};

/// Why WaitLoop::wait() returned.
enum class Wake : std::uint8_t {
  kData = 0,   ///< at least one attached reader has unread data
  kTimeout,    ///< nothing happened within the timeout
  kStop,       ///< request_stop() was called (wins over data)
  kError,      ///< the WaitSet failed; the loop should stop
};
std::string_view to_string(Wake wake) noexcept;

/// Waits on the DATA_AVAILABLE status of attached readers and on a shutdown guard condition.
///
/// The attached readers must outlive the loop (declare the loop after them). After a kData wake,
/// take from the readers: a reader whose data stays untaken keeps the condition triggered and the
/// next wait() returns at once.
class WaitLoop {
 public:
  WaitLoop();
  ~WaitLoop();
  WaitLoop(const WaitLoop&) = delete;
  WaitLoop& operator=(const WaitLoop&) = delete;

  /// Not real-time safe. Throws std::runtime_error if the WaitSet refuses the condition.
  template <class T, class P>
  void attach(Reader<T, P>& reader) { attach(reader.core()); }
  void attach(detail::ReaderCore& reader);

  /// Blocks for at most `timeout`. Real-time path: noexcept, no allocation after the first call
  /// (which starts the process watchdog's thread, if one is set).
  Wake wait(std::chrono::nanoseconds timeout) noexcept;

  /// Calls `on_wake(Wake)` after every wait() until a stop is requested, the WaitSet fails, or
  /// on_wake returns false. Returns the Wake that ended the loop (kStop, kError, or the last one).
  template <class F>
  Wake run(std::chrono::nanoseconds timeout, F&& on_wake) {
    return run_timed([timeout]() noexcept { return timeout; }, std::forward<F>(on_wake));
  }
  /// As run(), with each wait's timeout from `next_timeout()` (returns std::chrono::nanoseconds).
  template <class T, class F>
  Wake run_timed(T&& next_timeout, F&& on_wake) {
    for (;;) {
      const Wake wake = wait(next_timeout());
      if (wake == Wake::kStop || wake == Wake::kError) return wake;
      if (!on_wake(wake)) {
        disarm();
        return wake;
      }
    }
  }

  /// Thread-safe; wakes a blocked wait(). NOT async-signal-safe: from a signal handler use
  /// StopOnSignals (stop_signals.hpp).
  void request_stop() noexcept;

  /// A watchdog for every WaitLoop of this process created after the call: once a loop has waited,
  /// a thread checks that it comes back to wait() within `limit` each time it leaves it (the time
  /// inside wait() does not count). If it does not (the loop is hung, e.g. in a deadlock inside Fast
  /// DDS, and may ignore SIGTERM as well), the watchdog logs it and ends the process with
  /// `exit_code` at once (std::_Exit), so that its launcher's restart policy replaces it. The loop
  /// seeing a stop request (wait() returning kStop), a WaitSet error, the end of run() or ~WaitLoop
  /// disarm it: a stop request alone does not (a hung loop that gets SIGTERM is still ended). 0: no
  /// watchdog (the default). Not real-time safe; call once at start-up (service_main does, from
  /// NodeOptions::watchdog_s).
  static void set_process_watchdog(std::chrono::nanoseconds limit, int exit_code) noexcept;
  /// What the watchdog calls, on its own thread, before it ends a hung process: `hook(context)`
  /// (e.g. the hardware bridge's drives disabled, innfos::MotorGroup::emergency_disable). It must
  /// not wait for the hung thread, and must accept a null context (set and cleared concurrently
  /// with the watchdog). nullptr: none. Set it only while `context` lives.
  static void set_hang_hook(void (*hook)(void* context) noexcept, void* context) noexcept;
  /// The loop is done (what follows is shutdown, not a hang): no watchdog from now on. Thread-safe.
  void disarm() noexcept;
  bool stop_requested() const noexcept { return stop_.load(std::memory_order_acquire); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> stop_{false};
};

}  // namespace cdcr::dds
