#pragma once
/// @file
/// SIGINT/SIGTERM -> a clean stop. Triggering a DDS condition (a mutex and a condition variable) is
/// not async-signal-safe, so the handler only write()s the signal number to a self-pipe; a watcher
/// thread reads it and calls the stop callback in normal thread context.

#include <atomic>
#include <functional>
#include <thread>

namespace cdcr::dds {

class WaitLoop;

/// Installs SIGINT and SIGTERM handlers for its lifetime (one instance per process at a time).
class StopOnSignals {
 public:
  /// On a signal: `loop.request_stop()`. The loop must outlive this object.
  explicit StopOnSignals(WaitLoop& loop);
  /// On a signal: `on_signal(signal_number)`, from the watcher thread (may be called again for
  /// a second signal). Throws std::logic_error if another instance is alive, std::system_error if
  /// the pipe, the handlers or the thread cannot be set up.
  explicit StopOnSignals(std::function<void(int)> on_signal);
  /// Restores the previous handlers and joins the watcher thread.
  ~StopOnSignals();
  StopOnSignals(const StopOnSignals&) = delete;
  StopOnSignals& operator=(const StopOnSignals&) = delete;

  /// The last signal received (0: none yet).
  int last_signal() const noexcept { return last_signal_.load(std::memory_order_acquire); }

 private:
  void watch() noexcept;

  std::function<void(int)> on_signal_;
  std::atomic<int> last_signal_{0};
  int read_fd_ = -1;
  int write_fd_ = -1;
  std::thread watcher_;
};

}  // namespace cdcr::dds
