#pragma once
/// @file
/// Child processes of a launcher or a test: start, observe, signal, stop, always reap. No DDS.
///
/// Every child runs in its own process group (its pid is the group id), so a signal sent to it
/// reaches whatever it spawned, and a Ctrl-C at the terminal reaches only the launcher, which then
/// stops its children in order. Children get stdin from /dev/null, stdout and stderr in one log file
/// (or inherited), default signal dispositions, an empty signal mask, and no file descriptor of the
/// parent beyond 0-2 (a leaked descriptor of a DDS participant would keep shared memory alive).
/// A child is SIGKILLed by the kernel when the thread that started it ends (PR_SET_PDEATHSIG): a
/// launcher or test that dies without stopping its children (kill -9, a ctest timeout) leaves no
/// orphan service behind. So start children from a thread that lives as long as they should.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace cdcr::launch {

/// What to start.
struct ProcessSpec {
  std::string name;                              ///< for messages (e.g. "controller fnitsmc-a")
  std::vector<std::string> argv;                 ///< argv[0]: path of the executable (not searched)
  std::map<std::string, std::string> env;        ///< added to (or overriding) the parent's environment
  std::filesystem::path log_file;                ///< stdout+stderr, appended; empty: inherit the parent's
};

/// How a process ended (or that it has not).
struct ExitStatus {
  enum class Kind : std::uint8_t { kRunning = 0, kExited, kSignaled };
  Kind kind = Kind::kRunning;
  int code = 0;     ///< exit code when kExited
  int signal = 0;   ///< signal number when kSignaled

  bool running() const noexcept { return kind == Kind::kRunning; }
  /// Exited with code 0.
  bool success() const noexcept { return kind == Kind::kExited && code == 0; }
  /// "running", "exit code 3", "signal 9 (KILL)".
  std::string describe() const;
};

/// A signal's name without "SIG" ("KILL"), or its number as text.
std::string signal_name(int signal_number);
/// "KILL", "SIGKILL", "9" (and the same for TERM, INT, HUP, QUIT, USR1, USR2, STOP, CONT) -> number;
/// throws std::invalid_argument naming the text otherwise.
int parse_signal(const std::string& text);

/// Resolves an executable name: a name containing '/' is taken as is; otherwise the first of
/// `first_dir`/name and the PATH entries that is an executable file. nullopt when none is.
std::optional<std::filesystem::path> resolve_executable(const std::string& name,
                                                        const std::filesystem::path& first_dir);
/// The directory of the running executable (/proc/self/exe).
std::filesystem::path own_executable_dir();

/// Owns the children it started: the destructor stops every one still running (SIGTERM, grace,
/// SIGKILL) and reaps them all, so no process and no zombie outlives the group, even when a test
/// fails or throws. Not thread-safe (one owner thread).
class ProcessGroup {
 public:
  using Id = std::size_t;

  /// `grace`: how long stop() and stop_all() wait after SIGTERM before SIGKILL.
  explicit ProcessGroup(std::chrono::milliseconds grace = std::chrono::milliseconds(5000));
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  /// Starts a child. Throws std::system_error naming the executable when it cannot be started (not
  /// found, not executable, log file not writable).
  Id start(const ProcessSpec& spec);
  /// As start(), with stdout and stderr on `output_fd` instead of spec.log_file (the caller keeps,
  /// and closes, its own descriptor).
  Id start_with_output(const ProcessSpec& spec, int output_fd);

  /// Current status, reaping the child if it ended (and SIGKILLing what is left of its process group
  /// first, so a dead service's own children do not linger).
  ExitStatus poll(Id id);
  bool running(Id id) { return poll(id).running(); }
  /// Waits up to `timeout` for the child to end; returns its status (kRunning on timeout).
  ExitStatus wait(Id id, std::chrono::milliseconds timeout);
  /// Sends `signal_number` to the child's process group; false if it has already ended.
  bool signal(Id id, int signal_number);
  /// SIGTERM, wait `grace` (default: the group's), SIGKILL, reap. Returns how it ended.
  ExitStatus stop(Id id, std::optional<std::chrono::milliseconds> grace = std::nullopt);
  /// stop() for every running child at once (all get SIGTERM first, then one shared grace period).
  void stop_all(std::optional<std::chrono::milliseconds> grace = std::nullopt);

  pid_t pid(Id id) const;
  const ProcessSpec& spec(Id id) const;
  /// Ids of every child ever started, in start order.
  std::vector<Id> ids() const;
  /// Children still running (polls each).
  std::size_t running_count();

 private:
  struct Child {
    ProcessSpec spec;
    pid_t pid = -1;
    ExitStatus status;
  };
  Child& child(Id id);
  const Child& child(Id id) const;

  std::chrono::milliseconds grace_;
  std::vector<Child> children_;
};

/// A command run to completion.
struct CommandResult {
  ExitStatus status;
  std::string output;       ///< stdout and stderr interleaved
  bool timed_out = false;   ///< killed because `timeout` passed
  bool aborted = false;     ///< killed because keep_going() returned false
  std::chrono::milliseconds elapsed{0};
};

/// Runs `spec` (its log_file is ignored: output is captured) until it ends, `timeout` passes, or
/// `keep_going` (called about every 10 ms, may be empty) returns false; a command that does not end
/// by itself gets SIGTERM, then SIGKILL after `grace`, and is always reaped. Throws as
/// ProcessGroup::start.
CommandResult run_command(const ProcessSpec& spec, std::chrono::milliseconds timeout,
                          const std::function<bool()>& keep_going = {},
                          std::chrono::milliseconds grace = std::chrono::milliseconds(2000));

/// The last `max_lines` lines of a text file (empty if it cannot be read).
std::vector<std::string> tail_lines(const std::filesystem::path& file, std::size_t max_lines);

}  // namespace cdcr::launch
