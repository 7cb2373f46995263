#pragma once
// The fixture of the Fast DDS layer's tests (services_test.cpp, one_writer_test.cpp): a leased random
// domain, topic names unique to the process, a check that no Fast DDS segment is left in /dev/shm, and
// a child process with its stdout on a pipe.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "services/node.hpp"
#include "services/test/dds_test_support.hpp"
#include "services/test/shm_tracker.hpp"
#include "services/topics.hpp"

namespace cdcr::dds {

using Clock = std::chrono::steady_clock;

inline double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// What `f` threw as std::invalid_argument (a marker text if it threw nothing).
template <class F>
inline std::string invalid_argument_message(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no std::invalid_argument thrown)";
}

/// A fork+exec'd child with its stdout on a pipe; SIGKILLed and reaped on destruction if still there.
class Child {
 public:
  explicit Child(const std::vector<std::string>& args) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe2 failed");
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {   // only async-signal-safe calls until exec: the parent has DDS threads
      ::dup2(fds[1], STDOUT_FILENO);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(fds[1]);
    out_fd_ = fds[0];
  }
  ~Child() {
    if (pid_ > 0 && !status_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (out_fd_ >= 0) ::close(out_fd_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  const std::string& output() const { return output_; }

  /// Reads the child's stdout until it contains `text` (true) or the timeout passes.
  bool wait_for_output(const std::string& text, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (output_.find(text) == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) return false;
      pollfd p{out_fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char buf[256];
      const ssize_t n = ::read(out_fd_, buf, sizeof buf);
      if (n <= 0) return output_.find(text) != std::string::npos;   // child closed its stdout
      output_.append(buf, static_cast<std::size_t>(n));
    }
    return true;
  }

  /// Reads the rest of the child's stdout (after it exited: up to EOF).
  void drain() {
    pollfd p{out_fd_, POLLIN, 0};
    char buf[256];
    while (::poll(&p, 1, 100) > 0) {
      const ssize_t n = ::read(out_fd_, buf, sizeof buf);
      if (n <= 0) return;
      output_.append(buf, static_cast<std::size_t>(n));
    }
  }

  /// waitpid() with a timeout: the raw status, or nullopt if the child is still running.
  std::optional<int> wait_exit(std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (!status_) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        status_ = status;
        break;
      }
      if (Clock::now() > deadline) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    if (status_) drain();   // collect what the child printed last
    return status_;
  }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  std::string output_;
  std::optional<int> status_;
};

class DdsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    // [100, 232]: the other DDS test executables, which may run beside this one, use fixed domains
    // below 100. A domain is leased (an flock held for the test) so that two DdsTest processes run
    // by ctest -j never share one: their ports would be attributed to each other.
    for (int attempt = 0; attempt < 1000 && domain_lock_fd_ < 0; ++attempt) {
      const std::uint32_t domain = 100 + rd() % (kMaxDomainId - 99);
      const std::string lock = "/tmp/cdcr-test-domain-" + std::to_string(domain) + ".lock";
      const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
      ASSERT_GE(fd, 0) << lock << ": " << std::strerror(errno);
      if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
        domain_ = domain;
        domain_lock_fd_ = fd;
      } else {
        ::close(fd);
      }
    }
    ASSERT_GE(domain_lock_fd_, 0) << "every domain in [100, " << kMaxDomainId << "] is leased by another test";
    suffix_ = "_" + std::to_string(::getpid()) + "_" + std::to_string(rd() % 100000);
  }

  void TearDown() override {
    // Every participant of the test is gone by now (locals of the test body), children are reaped.
    const auto left = shm_.leftovers();
    EXPECT_TRUE(left.empty()) << "Fast DDS left " << left.size() << " shared-memory file(s), e.g. /dev/shm/"
                              << (left.empty() ? "" : left.front());
    if (domain_lock_fd_ >= 0) ::close(domain_lock_fd_);   // releases the lease
  }

  std::string topic(const std::string& base) const { return base + suffix_; }
  Participant participant() const {
    return Participant(domain_, std::string(qos::kParticipantLocal), CDCR_QOS_FILE);
  }

  std::uint32_t domain_ = 0;
  int domain_lock_fd_ = -1;
  std::string suffix_;
  test::ShmTracker shm_;
};

}  // namespace cdcr::dds
