#include "services/wait_loop.hpp"

#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>

namespace cdcr::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::string_view to_string(Wake wake) noexcept {
  switch (wake) {
    case Wake::kData: return "data";
    case Wake::kTimeout: return "timeout";
    case Wake::kStop: return "stop";
    case Wake::kError: return "error";
  }
  return "unknown";
}

namespace {
std::atomic<std::int64_t> g_watchdog_ns{0};
std::atomic<int> g_watchdog_exit_code{1};
using HangHook = void (*)(void*) noexcept;
std::atomic<HangHook> g_hang_hook{nullptr};
std::atomic<void*> g_hang_context{nullptr};
}  // namespace

struct WaitLoop::Impl {
  fdds::WaitSet wait_set;
  fdds::GuardCondition stop_guard;
  std::vector<fdds::StatusCondition*> attached;
  fdds::ConditionSeq active;   // reused by every wait(): no allocation once it has grown

  // The watchdog: when the loop last left wait() (0: inside it, not started, or disarmed).
  std::int64_t watchdog_ns = g_watchdog_ns.load();
  int watchdog_exit_code = g_watchdog_exit_code.load();
  std::atomic<std::uint64_t> busy_since_ns{0};
  std::atomic<bool> disarmed{false};
  std::thread watchdog;
  std::mutex watchdog_mutex;
  std::condition_variable watchdog_cv;
  bool watchdog_quit = false;

  void start_watchdog() {
    watchdog = std::thread([this] {
      const auto limit = std::chrono::nanoseconds(watchdog_ns);
      const auto period = std::max<std::chrono::nanoseconds>(limit / 4, std::chrono::milliseconds(10));
      // The same busy spell seen on kChecks checks in a row as well as older than the limit: a
      // process stopped (SIGSTOP) and continued, whose watchdog wakes first, is not taken for hung.
      constexpr int kChecks = 4;
      std::uint64_t last_since = 0;
      int seen = 0;
      std::unique_lock lock(watchdog_mutex);
      while (!watchdog_cv.wait_for(lock, period, [this] { return watchdog_quit; })) {
        const std::uint64_t since = busy_since_ns.load(std::memory_order_acquire);
        const std::uint64_t now = monotonic_ns();
        seen = since != 0 && since == last_since ? seen + 1 : 1;
        last_since = since;
        if (since == 0 || seen < kChecks || disarmed.load(std::memory_order_acquire) || now <= since ||
            now - since <= static_cast<std::uint64_t>(watchdog_ns))
          continue;
        if (const HangHook hook = g_hang_hook.load(); hook != nullptr) hook(g_hang_context.load());
        // Straight to stderr, not through spdlog: the hung thread may hold the logger's lock.
        char line[256];
        const int n = std::snprintf(line, sizeof line,
                                    "[critical] watchdog: the service loop has not come back to wait for its inputs "
                                    "for %.1f s (limit %.1f s): it is hung (a deadlock, e.g. inside Fast DDS); "
                                    "exiting with code %d for its launcher to restart it\n",
                                    static_cast<double>(now - since) * 1e-9, static_cast<double>(watchdog_ns) * 1e-9,
                                    watchdog_exit_code);
        if (n > 0) (void)!::write(STDERR_FILENO, line, static_cast<std::size_t>(std::min<int>(n, sizeof line - 1)));
        std::_Exit(watchdog_exit_code);
      }
    });
  }
  void stop_watchdog() noexcept {
    if (!watchdog.joinable()) return;
    {
      std::lock_guard lock(watchdog_mutex);
      watchdog_quit = true;
    }
    watchdog_cv.notify_all();
    watchdog.join();
  }
};

void WaitLoop::set_process_watchdog(std::chrono::nanoseconds limit, int exit_code) noexcept {
  g_watchdog_ns.store(limit.count() > 0 ? limit.count() : 0);
  g_watchdog_exit_code.store(exit_code);
}

WaitLoop::WaitLoop() : impl_(std::make_unique<Impl>()) {
  if (impl_->wait_set.attach_condition(impl_->stop_guard) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("dds: cannot attach the stop guard condition to the wait set");
  }
  impl_->active.reserve(8);
}

WaitLoop::~WaitLoop() {
  impl_->stop_watchdog();
  for (fdds::StatusCondition* condition : impl_->attached) impl_->wait_set.detach_condition(*condition);
  impl_->wait_set.detach_condition(impl_->stop_guard);
}

void WaitLoop::attach(detail::ReaderCore& reader) {
  fdds::StatusCondition& condition = reader.data_condition();
  if (impl_->wait_set.attach_condition(condition) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("dds: cannot attach the reader of '" + reader.topic_name() +
                             "' to the wait set");
  }
  impl_->attached.push_back(&condition);
  impl_->active.reserve(impl_->attached.size() + 1);
}

Wake WaitLoop::wait(std::chrono::nanoseconds timeout) noexcept {
  // Disarmed by the loop's own thread once it sees the stop: a loop hung when a SIGTERM comes never
  // gets here, and its watchdog still ends it (the hardware bridge's drives disabled first).
  if (stop_requested()) {
    disarm();
    return Wake::kStop;
  }
  try {
    if (impl_->watchdog_ns > 0 && !impl_->watchdog.joinable()) impl_->start_watchdog();
    const auto ns = timeout.count() < 0 ? 0 : timeout.count();
    const eprosima::fastrtps::Duration_t dds_timeout(static_cast<std::int32_t>(ns / 1'000'000'000),
                                                     static_cast<std::uint32_t>(ns % 1'000'000'000));
    impl_->busy_since_ns.store(0, std::memory_order_release);
    const ReturnCode_t rc = impl_->wait_set.wait(impl_->active, dds_timeout);
    impl_->busy_since_ns.store(monotonic_ns(), std::memory_order_release);
    if (stop_requested()) {
      disarm();
      return Wake::kStop;
    }
    if (rc == ReturnCode_t::RETCODE_TIMEOUT) return Wake::kTimeout;
    if (rc != ReturnCode_t::RETCODE_OK) {
      disarm();
      return Wake::kError;
    }
    return Wake::kData;
  } catch (...) {
    disarm();
    return Wake::kError;
  }
}

void WaitLoop::set_hang_hook(void (*hook)(void* context) noexcept, void* context) noexcept {
  // Two atomics, not one: a watchdog reading between the stores may pair a hook with a null
  // context (hooks check for it), never with another hook's context.
  g_hang_hook.store(nullptr);
  g_hang_context.store(context);
  g_hang_hook.store(hook);
}

void WaitLoop::disarm() noexcept { impl_->disarmed.store(true, std::memory_order_release); }

void WaitLoop::request_stop() noexcept {
  stop_.store(true, std::memory_order_release);
  impl_->stop_guard.set_trigger_value(true);
}

}  // namespace cdcr::dds
