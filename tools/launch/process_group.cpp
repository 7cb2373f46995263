#include "tools/launch/process_group.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <thread>

extern char** environ;

namespace cdcr::launch {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

constexpr milliseconds kPollPeriod{5};

struct SignalNameEntry {
  const char* name;
  int number;
};
constexpr SignalNameEntry kSignalNames[] = {
    {"HUP", SIGHUP},   {"INT", SIGINT},   {"QUIT", SIGQUIT}, {"ABRT", SIGABRT}, {"KILL", SIGKILL},
    {"SEGV", SIGSEGV}, {"PIPE", SIGPIPE}, {"ALRM", SIGALRM}, {"TERM", SIGTERM}, {"USR1", SIGUSR1},
    {"USR2", SIGUSR2}, {"STOP", SIGSTOP}, {"CONT", SIGCONT}, {"BUS", SIGBUS},   {"FPE", SIGFPE},
    {"ILL", SIGILL}};

ExitStatus from_wait_status(int status) {
  ExitStatus s;
  if (WIFEXITED(status)) {
    s.kind = ExitStatus::Kind::kExited;
    s.code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    s.kind = ExitStatus::Kind::kSignaled;
    s.signal = WTERMSIG(status);
  }
  return s;
}

std::vector<std::string> merged_environment(const std::map<std::string, std::string>& extra) {
  std::vector<std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    const std::string_view entry(*e);
    const auto eq = entry.find('=');
    const std::string key(entry.substr(0, eq));
    if (!extra.contains(key)) env.emplace_back(entry);
  }
  for (const auto& [key, value] : extra) env.push_back(key + "=" + value);
  return env;
}

constexpr int kDefaultSignals[] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGPIPE, SIGCHLD, SIGUSR1, SIGUSR2};

// Spawns argv with stdout/stderr on `out_fd` (-1: inherit). Returns the pid; throws std::system_error.
//
// fork + exec rather than posix_spawn for one thing posix_spawn cannot do: PR_SET_PDEATHSIG, so a
// child is SIGKILLed when its parent dies without stopping it (a test killed by ctest's timeout, a
// launcher killed with -9) instead of living on as an orphan. Between fork and exec the child only
// makes async-signal-safe calls (the parent may have other threads, e.g. DDS's).
pid_t spawn(const ProcessSpec& spec, int out_fd) {
  if (spec.argv.empty() || spec.argv.front().empty()) {
    throw std::invalid_argument("launch: process '" + spec.name + "' has no executable");
  }
  // Everything the child needs is built before the fork.
  std::vector<std::string> env_strings = merged_environment(spec.env);
  std::vector<char*> envp;
  envp.reserve(env_strings.size() + 1);
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> argv_strings = spec.argv;
  std::vector<char*> argv;
  argv.reserve(argv_strings.size() + 1);
  for (auto& a : argv_strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int dev_null = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (dev_null < 0) throw std::system_error(errno, std::generic_category(), "launch: open /dev/null");
  int report[2];   // the child writes errno here if exec fails; CLOEXEC: EOF means exec succeeded
  if (::pipe2(report, O_CLOEXEC) != 0) {
    ::close(dev_null);
    throw std::system_error(errno, std::generic_category(), "launch: pipe");
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(dev_null);
    ::close(report[0]);
    ::close(report[1]);
    throw std::system_error(err, std::generic_category(), "launch: fork for '" + spec.name + "'");
  }
  if (pid == 0) {
    // Own process group (pgid = pid): a signal to -pid reaches the child's own children, and the
    // terminal's Ctrl-C reaches only the launcher.
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);   // the parent died before the prctl
    struct sigaction dfl {};
    dfl.sa_handler = SIG_DFL;
    sigemptyset(&dfl.sa_mask);
    for (const int sig : kDefaultSignals) ::sigaction(sig, &dfl, nullptr);
    sigset_t empty;
    sigemptyset(&empty);
    ::sigprocmask(SIG_SETMASK, &empty, nullptr);
    ::dup2(dev_null, 0);
    if (out_fd >= 0) {
      ::dup2(out_fd, 1);
      ::dup2(out_fd, 2);
    }
    // Nothing of the parent's beyond 0-2 (DDS sockets and shared-memory files of a test process);
    // the report pipe is CLOEXEC and closes with the exec.
    const int keep = report[1];
    if (keep > 3) ::close_range(3, static_cast<unsigned>(keep - 1), 0);
    ::close_range(static_cast<unsigned>(keep + 1), ~0U, 0);
    ::execve(argv.front(), argv.data(), envp.data());
    const int err = errno;
    [[maybe_unused]] const ssize_t n = ::write(keep, &err, sizeof err);
    ::_exit(127);
  }
  ::setpgid(pid, pid);   // also in the parent: no window in which a signal to -pid misses the child
  ::close(dev_null);
  ::close(report[1]);
  int child_errno = 0;
  ssize_t n = 0;
  do {
    n = ::read(report[0], &child_errno, sizeof child_errno);
  } while (n < 0 && errno == EINTR);
  ::close(report[0]);
  if (n == static_cast<ssize_t>(sizeof child_errno)) {
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    throw std::system_error(child_errno, std::generic_category(),
                            "launch: cannot start '" + spec.name + "' (" + spec.argv.front() + ")");
  }
  return pid;
}

// Reaps `pid` if it ended: SIGKILLs what is left of its process group while the zombie still holds
// the group id (so the id cannot have been reused), then collects the status.
std::optional<ExitStatus> try_reap(pid_t pid) {
  siginfo_t info{};
  if (::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) != 0) {
    // Reaped elsewhere (SIGCHLD ignored in the parent): ended, status unknown (exit code -1).
    if (errno == ECHILD) return ExitStatus{ExitStatus::Kind::kExited, -1, 0};
    return std::nullopt;
  }
  if (info.si_pid == 0) return std::nullopt;
  ::kill(-pid, SIGKILL);   // ESRCH when the group is empty but for the zombie: fine
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return from_wait_status(status);
}

}  // namespace

std::string ExitStatus::describe() const {
  switch (kind) {
    case Kind::kRunning:
      return "running";
    case Kind::kExited:
      return "exit code " + std::to_string(code);
    case Kind::kSignaled:
      return "signal " + std::to_string(signal) + " (" + signal_name(signal) + ")";
  }
  return "unknown";
}

std::string signal_name(int signal_number) {
  for (const auto& e : kSignalNames) {
    if (e.number == signal_number) return e.name;
  }
  return std::to_string(signal_number);
}

int parse_signal(const std::string& text) {
  std::string name = text;
  for (auto& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (name.starts_with("SIG")) name = name.substr(3);
  for (const auto& e : kSignalNames) {
    if (name == e.name) return e.number;
  }
  if (!name.empty() && name.find_first_not_of("0123456789") == std::string::npos && name.size() < 3) {
    const int n = std::stoi(name);
    if (n > 0 && n < NSIG) return n;
  }
  throw std::invalid_argument("unknown signal '" + text + "' (expected KILL, TERM, INT, HUP, ...)");
}

std::optional<fs::path> resolve_executable(const std::string& name, const fs::path& first_dir) {
  if (name.empty()) return std::nullopt;
  const auto executable = [](const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
  };
  if (name.find('/') != std::string::npos) {
    if (executable(name)) return fs::path(name);
    return std::nullopt;
  }
  if (!first_dir.empty() && executable(first_dir / name)) return first_dir / name;
  const char* path_env = std::getenv("PATH");
  std::string_view path = path_env != nullptr ? path_env : "/usr/local/bin:/usr/bin:/bin";
  while (!path.empty()) {
    const auto colon = path.find(':');
    const std::string_view dir = path.substr(0, colon);
    if (!dir.empty() && executable(fs::path(dir) / name)) return fs::path(dir) / name;
    if (colon == std::string_view::npos) break;
    path.remove_prefix(colon + 1);
  }
  return std::nullopt;
}

fs::path own_executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path{} : exe.parent_path();
}

ProcessGroup::ProcessGroup(milliseconds grace) : grace_(grace) {}

ProcessGroup::~ProcessGroup() {
  try {
    stop_all();
  } catch (...) {
    // A destructor must not throw; stop_all only throws on bad ids, which cannot happen here.
  }
}

ProcessGroup::Child& ProcessGroup::child(Id id) {
  if (id >= children_.size()) throw std::out_of_range("launch: no process with id " + std::to_string(id));
  return children_[id];
}
const ProcessGroup::Child& ProcessGroup::child(Id id) const {
  if (id >= children_.size()) throw std::out_of_range("launch: no process with id " + std::to_string(id));
  return children_[id];
}

ProcessGroup::Id ProcessGroup::start(const ProcessSpec& spec) {
  int out_fd = -1;
  if (!spec.log_file.empty()) {
    std::error_code ec;
    if (spec.log_file.has_parent_path()) fs::create_directories(spec.log_file.parent_path(), ec);
    out_fd = ::open(spec.log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (out_fd < 0) {
      throw std::system_error(errno, std::generic_category(),
                              "launch: cannot open log file " + spec.log_file.string() + " of '" + spec.name + "'");
    }
  }
  pid_t pid = -1;
  try {
    pid = spawn(spec, out_fd);
  } catch (...) {
    if (out_fd >= 0) ::close(out_fd);
    throw;
  }
  if (out_fd >= 0) ::close(out_fd);
  children_.push_back(Child{spec, pid, {}});
  return children_.size() - 1;
}

ExitStatus ProcessGroup::poll(Id id) {
  Child& c = child(id);
  if (!c.status.running()) return c.status;
  if (const auto ended = try_reap(c.pid)) c.status = *ended;
  return c.status;
}

ExitStatus ProcessGroup::wait(Id id, milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    const ExitStatus s = poll(id);
    if (!s.running() || Clock::now() >= deadline) return s;
    std::this_thread::sleep_for(kPollPeriod);
  }
}

bool ProcessGroup::signal(Id id, int signal_number) {
  if (!poll(id).running()) return false;
  return ::kill(-child(id).pid, signal_number) == 0;
}

ExitStatus ProcessGroup::stop(Id id, std::optional<milliseconds> grace) {
  if (!poll(id).running()) return child(id).status;
  const pid_t pid = child(id).pid;
  ::kill(-pid, SIGTERM);
  ::kill(-pid, SIGCONT);   // a stopped child would never see the SIGTERM
  ExitStatus s = wait(id, grace.value_or(grace_));
  if (s.running()) {
    ::kill(-pid, SIGKILL);
    s = wait(id, milliseconds(60'000));   // SIGKILL cannot be ignored: this returns promptly
  }
  return s;
}

void ProcessGroup::stop_all(std::optional<milliseconds> grace) {
  std::vector<Id> live;
  for (Id id = 0; id < children_.size(); ++id) {
    if (poll(id).running()) live.push_back(id);
  }
  for (const Id id : live) {
    ::kill(-children_[id].pid, SIGTERM);
    ::kill(-children_[id].pid, SIGCONT);
  }
  const auto deadline = Clock::now() + grace.value_or(grace_);
  for (;;) {
    bool any = false;
    for (const Id id : live) any = poll(id).running() || any;
    if (!any || Clock::now() >= deadline) break;
    std::this_thread::sleep_for(kPollPeriod);
  }
  for (const Id id : live) {
    if (poll(id).running()) {
      ::kill(-children_[id].pid, SIGKILL);
      wait(id, milliseconds(60'000));
    }
  }
}

ProcessGroup::Id ProcessGroup::start_with_output(const ProcessSpec& spec, int output_fd) {
  const pid_t pid = spawn(spec, output_fd);
  children_.push_back(Child{spec, pid, {}});
  return children_.size() - 1;
}

pid_t ProcessGroup::pid(Id id) const { return child(id).pid; }
const ProcessSpec& ProcessGroup::spec(Id id) const { return child(id).spec; }

std::vector<ProcessGroup::Id> ProcessGroup::ids() const {
  std::vector<Id> out(children_.size());
  for (Id id = 0; id < children_.size(); ++id) out[id] = id;
  return out;
}

std::size_t ProcessGroup::running_count() {
  std::size_t n = 0;
  for (Id id = 0; id < children_.size(); ++id) n += poll(id).running() ? 1 : 0;
  return n;
}

CommandResult run_command(const ProcessSpec& spec, milliseconds timeout,
                          const std::function<bool()>& keep_going, milliseconds grace) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    throw std::system_error(errno, std::generic_category(), "launch: pipe for '" + spec.name + "'");
  }
  ProcessSpec captured = spec;
  captured.log_file.clear();
  CommandResult result;
  const auto start = Clock::now();
  ProcessGroup group(grace);
  ProcessGroup::Id id = 0;
  try {
    id = group.start_with_output(captured, fds[1]);
  } catch (...) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw;
  }
  ::close(fds[1]);
  const auto deadline = start + timeout;
  bool eof = false;
  char buffer[4096];
  for (;;) {
    if (!eof) {
      pollfd pfd{fds[0], POLLIN, 0};
      if (::poll(&pfd, 1, static_cast<int>(kPollPeriod.count() * 2)) > 0) {
        const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
        if (n > 0) {
          result.output.append(buffer, static_cast<std::size_t>(n));
        } else if (n == 0 || errno != EINTR) {
          eof = true;
        }
      }
    } else {
      std::this_thread::sleep_for(kPollPeriod);
    }
    // The command may have left a child holding the pipe: its own end decides, not the EOF.
    if (!group.running(id)) break;
    if (Clock::now() >= deadline) {
      result.timed_out = true;
      break;
    }
    if (keep_going && !keep_going()) {
      result.aborted = true;
      break;
    }
  }
  result.status = group.stop(id);
  // Whatever is still buffered (the process ended; its group was SIGKILLed, so no writer is left).
  ::fcntl(fds[0], F_SETFL, O_NONBLOCK);
  for (;;) {
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n <= 0) break;
    result.output.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  result.elapsed = std::chrono::duration_cast<milliseconds>(Clock::now() - start);
  return result;
}

std::vector<std::string> tail_lines(const fs::path& file, std::size_t max_lines) {
  std::ifstream in(file);
  std::deque<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    lines.push_back(std::move(line));
    if (lines.size() > max_lines) lines.pop_front();
  }
  return {lines.begin(), lines.end()};
}

}  // namespace cdcr::launch
