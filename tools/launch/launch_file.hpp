#pragma once
/// @file
/// The launch file of cdcr-launch (YAML): environment, processes, and an optional script.
///
/// ```yaml
/// recording: "{log_dir}/recording.mcap"   # optional: what {recording} stands for
/// stop_grace_s: 5                         # optional: SIGTERM -> SIGKILL grace when stopping
/// start_gap_s: 0                          # optional: pause between the starts of the processes
/// progress:                               # optional: while a run or sleep step runs, every period_s
///   process: plant                        #   print the newest line of this process's log
///   match: "real-time factor"             #   that contains this text
///   period_s: 10                          #   (default 10)
/// environment: {CDCR_CLOCK: lockstep}     # optional: added to every child's environment
/// processes:
///   - name: plant                         # unique; the log is <log_dir>/<name>.log
///     command: cdcr-plant                 # resolved in the launcher's directory first, then PATH
///     args: [--log-level, info]           # optional
///     restart: never                      # never (default) | on-failure
///     max_restarts: 3                     # on-failure only (default 3)
///     delay_s: 1.0                        # on-failure only: wait before restarting (default 1)
///     required: true                      # default true: its unexpected end ends the run (exit 1)
///     ready: "started"                    # optional: wait for this text in its log before going on
///     ready_timeout_s: 30                 # default 30
/// script:                                 # optional; without it the system runs until Ctrl-C
///   - run: [cdcr-supervisor, status]      # argv; argv[0] resolved as a command
///     expect_exit: 0                      # default 0
///     timeout_s: 60                       # default 60 (per attempt)
///     attempts: 1                         # default 1: tries until the expected exit code
///     retry_delay_s: 0.5                  # between attempts (default 0.5)
///   - sleep_s: 1.5
///   - kill: plant                         # fault injection: the exit counts as a crash
///     signal: KILL                        # KILL (default) | TERM | INT | ...
///   - start: plant                        # start a process that is not running
///   - stop: plant                         # orderly stop: SIGTERM, grace, SIGKILL; not a failure
/// ```
/// `{recording}`, `{log_dir}` and `{launch_dir}` (the launch file's own folder, absolute) in args, run
/// argv and environment values are substituted: a launch file names its configuration files as
/// `{launch_dir}/...` so that it works from any folder.

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace cdcr::launch {

/// A launch file that cannot be used: names the file and the key (e.g. "processes[2].restart").
/// An invalid_argument, so run_guarded maps it to exit code 2.
class LaunchFileError : public std::invalid_argument {
 public:
  LaunchFileError(const std::filesystem::path& file, const std::string& key, const std::string& message);
  const std::string& key() const noexcept { return key_; }

 private:
  std::string key_;
};

enum class RestartPolicy : std::uint8_t { kNever = 0, kOnFailure };

struct ProcessEntry {
  std::string key;            ///< "processes[i]", for messages
  std::string name;
  std::string command;
  std::vector<std::string> args;
  RestartPolicy restart = RestartPolicy::kNever;
  int max_restarts = 3;
  double delay_s = 1.0;
  bool required = true;
  std::string ready;          ///< empty: no wait
  double ready_timeout_s = 30.0;
};

struct ScriptStep {
  enum class Kind : std::uint8_t { kRun = 0, kSleep, kKill, kStart, kStop };
  std::string key;            ///< "script[i]"
  Kind kind = Kind::kRun;
  std::vector<std::string> argv;   ///< kRun
  int expect_exit = 0;             ///< kRun
  double timeout_s = 60.0;         ///< kRun, per attempt
  int attempts = 1;                ///< kRun: tries until the exit code is the expected one
  double retry_delay_s = 0.5;      ///< kRun
  double sleep_s = 0.0;            ///< kSleep
  std::string target;              ///< kKill, kStart, kStop: a process name
  int signal = 9;                  ///< kKill
  /// "run cdcr-supervisor wait --state idle", "kill -KILL controller-a", ...
  std::string describe() const;
};

/// What a long script step prints meanwhile (LaunchFile::progress).
struct Progress {
  std::string process;   ///< whose log (a process of the file)
  std::string match;     ///< the newest line containing this text
  double period_s = 10.0;
};

struct LaunchFile {
  std::filesystem::path file;
  std::vector<std::pair<std::string, std::string>> environment;
  std::vector<ProcessEntry> processes;
  bool has_script = false;
  std::vector<ScriptStep> script;
  std::string recording = "{log_dir}/recording.mcap";
  double stop_grace_s = 5.0;
  double start_gap_s = 0.0;
  std::optional<Progress> progress;

  /// Reads and checks `file`. Throws LaunchFileError (unreadable file, YAML syntax, unknown or
  /// missing key, wrong type, duplicate name, a step naming an unknown process).
  static LaunchFile load(const std::filesystem::path& file);
  /// The same from text; `file` is only used in messages.
  static LaunchFile parse(const std::string& text, const std::filesystem::path& file);

  const ProcessEntry* find(const std::string& name) const;
};

/// Replaces every `{name}` of `vars` in `text`; other braces are left alone.
std::string substitute(std::string text, const std::map<std::string, std::string>& vars);

}  // namespace cdcr::launch
