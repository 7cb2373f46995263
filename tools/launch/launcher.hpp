#pragma once
/// @file
/// Runs a launch file: starts its processes, runs its script (or waits for a stop request), and
/// stops everything. No DDS: the launcher only passes the domain, clock and QoS settings on to the
/// services through their environment (CDCR_DOMAIN, CDCR_CLOCK, FASTRTPS_DEFAULT_PROFILES_FILE,
/// CDCR_QOS_PROFILE, see services/node.hpp).

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "tools/launch/launch_file.hpp"
#include "tools/launch/process_group.hpp"

namespace cdcr::launch {

struct LaunchOptions {
  std::optional<std::uint32_t> domain_id;      ///< overrides the file's CDCR_DOMAIN
  std::optional<std::string> clock;            ///< "wall" | "lockstep": overrides the file's CDCR_CLOCK
  std::optional<std::string> qos_file;         ///< FASTRTPS_DEFAULT_PROFILES_FILE
  std::optional<std::string> qos_profile;      ///< CDCR_QOS_PROFILE
  std::optional<std::string> host_qos_file;    ///< CDCR_QOS_HOST_FILE
  std::optional<std::string> security_dir;     ///< CDCR_SECURITY_DIR (each process names its --identity)
  std::optional<int> rt_priority;              ///< CDCR_RT_PRIORITY (the launcher itself keeps its scheduler)
  std::optional<std::string> log_level;        ///< CDCR_LOG_LEVEL (the launcher's own too)
  bool ros2_names = false;                     ///< CDCR_ROS2_NAMES=1
  std::filesystem::path log_dir;               ///< empty: cdcr-logs/<file stem>-<UTC time> in the cwd
  std::filesystem::path executable_dir;        ///< searched before PATH; empty: own_executable_dir()
  std::optional<double> stop_grace_s;          ///< overrides the file's stop_grace_s
  std::optional<double> start_gap_s;           ///< overrides the file's start_gap_s
  std::size_t tail_lines = 20;                 ///< log lines shown for a failed process
};

/// Exit codes of Launcher::run (the convention of services/node.hpp).
inline constexpr int kLaunchOk = 0;
inline constexpr int kLaunchFailed = 1;

class Launcher {
 public:
  /// Resolves every command and substitutes the placeholders. Throws LaunchFileError naming the key
  /// of a command that is not found (unless `allow_unresolved`, for --dry-run).
  Launcher(LaunchFile file, LaunchOptions options, bool allow_unresolved = false);

  /// What run() would do: environment, resolved command lines, script.
  void describe(std::ostream& out) const;

  /// Starts, runs the script or waits until `stop_requested`, stops all. kLaunchOk after a script that
  /// succeeded or a stop request; kLaunchFailed when a required process ended unexpectedly (named,
  /// with its exit status and the end of its log), a ready line did not come, or a script step failed.
  /// Output of `run` steps goes to `out`.
  int run(const std::atomic<bool>& stop_requested, std::ostream& out);

  const std::filesystem::path& log_dir() const noexcept { return log_dir_; }
  /// The environment every child gets on top of the launcher's.
  const std::map<std::string, std::string>& child_environment() const noexcept { return env_; }

 private:
  struct Managed {
    const ProcessEntry* entry = nullptr;
    std::vector<std::string> argv;      // resolved executable + substituted args
    bool resolved = false;
    std::filesystem::path log_file;
    std::optional<ProcessGroup::Id> id; // the current run
    bool handled = true;                // the current run's end was dealt with (or none is running)
    bool expected_exit = false;         // we asked it to stop
    int restarts = 0;
    std::optional<std::chrono::steady_clock::time_point> restart_at;
  };

  Managed& managed(const std::string& name);
  bool start(Managed& m, bool wait_ready, const std::atomic<bool>& stop_requested);
  /// Deals with processes that ended and due restarts. False (failure_ set) when the run must end.
  bool check_processes();
  bool run_step(const ScriptStep& step, std::size_t index, const std::atomic<bool>& stop_requested,
                std::ostream& out);
  void stop_everything();
  void log_tail(const Managed& m) const;
  /// The progress line of the file's `progress` (the newest matching log line) for a running step.
  void print_progress(std::size_t step, std::chrono::steady_clock::duration running);

  LaunchFile file_;
  LaunchOptions options_;
  std::filesystem::path log_dir_;
  std::map<std::string, std::string> env_;
  std::vector<Managed> managed_;
  std::vector<std::vector<std::string>> step_argv_;   // per script step (run steps), resolved
  std::vector<bool> step_resolved_;
  ProcessGroup group_;
};

}  // namespace cdcr::launch
