#include "services/stop_signals.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <stdexcept>
#include <system_error>

#include "services/wait_loop.hpp"

namespace cdcr::dds {

namespace {

// The handler may only touch these: a lock-free atomic fd and write(2), both async-signal-safe.
std::atomic<int> g_write_fd{-1};
static_assert(std::atomic<int>::is_always_lock_free);

constexpr int kSignals[] = {SIGINT, SIGTERM};
struct sigaction g_previous[2];

extern "C" void on_stop_signal(int signal_number) {
  const int saved_errno = errno;
  const int fd = g_write_fd.load(std::memory_order_relaxed);
  if (fd >= 0) {
    const auto byte = static_cast<unsigned char>(signal_number);
    [[maybe_unused]] const ssize_t n = ::write(fd, &byte, 1);   // non-blocking: a full pipe drops it
  }
  errno = saved_errno;
}

[[noreturn]] void throw_errno(const char* what) {
  throw std::system_error(errno, std::generic_category(), what);
}

}  // namespace

StopOnSignals::StopOnSignals(WaitLoop& loop)
    : StopOnSignals([&loop](int) { loop.request_stop(); }) {}

StopOnSignals::StopOnSignals(std::function<void(int)> on_signal) : on_signal_(std::move(on_signal)) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw_errno("dds: pipe2 for the stop signals");
  read_fd_ = fds[0];
  write_fd_ = fds[1];
  if (::fcntl(write_fd_, F_SETFL, O_NONBLOCK) != 0) {
    ::close(read_fd_);
    ::close(write_fd_);
    throw_errno("dds: fcntl O_NONBLOCK on the stop-signal pipe");
  }
  int expected = -1;
  if (!g_write_fd.compare_exchange_strong(expected, write_fd_)) {
    ::close(read_fd_);
    ::close(write_fd_);
    throw std::logic_error("dds: only one StopOnSignals may be alive at a time");
  }
  try {
    watcher_ = std::thread([this] { watch(); });
  } catch (...) {
    g_write_fd.store(-1);
    ::close(read_fd_);
    ::close(write_fd_);
    throw;
  }
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  for (int i = 0; i < 2; ++i) {
    if (::sigaction(kSignals[i], &action, &g_previous[i]) != 0) {
      for (int j = 0; j < i; ++j) ::sigaction(kSignals[j], &g_previous[j], nullptr);
      const int err = errno;
      const unsigned char quit = 0;
      [[maybe_unused]] const ssize_t n = ::write(write_fd_, &quit, 1);
      watcher_.join();
      g_write_fd.store(-1);
      ::close(read_fd_);
      ::close(write_fd_);
      throw std::system_error(err, std::generic_category(), "dds: sigaction for the stop signals");
    }
  }
}

StopOnSignals::~StopOnSignals() {
  for (int i = 0; i < 2; ++i) ::sigaction(kSignals[i], &g_previous[i], nullptr);
  g_write_fd.store(-1);
  // Byte 0 is not a signal number: it tells the watcher to leave (which keeps draining the pipe).
  const unsigned char quit = 0;
  while (::write(write_fd_, &quit, 1) < 0 && (errno == EINTR || errno == EAGAIN)) {
  }
  watcher_.join();
  ::close(read_fd_);
  ::close(write_fd_);
}

void StopOnSignals::watch() noexcept {
  for (;;) {
    unsigned char byte = 0;
    const ssize_t n = ::read(read_fd_, &byte, 1);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0 || byte == 0) return;
    last_signal_.store(byte, std::memory_order_release);
    try {
      on_signal_(byte);
    } catch (...) {
      // A throwing callback must not take the process down from a background thread.
    }
  }
}

}  // namespace cdcr::dds
