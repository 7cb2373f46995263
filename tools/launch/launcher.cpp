#include "tools/launch/launcher.hpp"

#include <signal.h>
#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <ctime>
#include <fstream>
#include <sstream>
#include <string_view>
#include <thread>

namespace cdcr::launch {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

constexpr milliseconds kMonitorPeriod{10};

milliseconds to_ms(double seconds) { return milliseconds(static_cast<std::int64_t>(seconds * 1000.0 + 0.5)); }

fs::path default_log_dir(const fs::path& file) {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &utc);
  return fs::path("cdcr-logs") / (file.stem().string() + "-" + stamp + "-" + std::to_string(::getpid()));
}

std::string join(const std::vector<std::string>& argv) {
  std::string text;
  for (const auto& a : argv) {
    if (!text.empty()) text += ' ';
    const bool quote = a.empty() || a.find_first_of(" \t'\"$") != std::string::npos;
    text += quote ? "'" + a + "'" : a;
  }
  return text;
}

// Text appended to `file` after byte `offset` contains `needle`.
bool log_contains(const fs::path& file, std::uintmax_t offset, const std::string& needle) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  in.seekg(static_cast<std::streamoff>(offset));
  std::stringstream text;
  text << in.rdbuf();
  return text.str().find(needle) != std::string::npos;
}

}  // namespace

Launcher::Launcher(LaunchFile file, LaunchOptions options, bool allow_unresolved)
    : file_(std::move(file)), options_(std::move(options)),
      group_(to_ms(options_.stop_grace_s.value_or(file_.stop_grace_s))) {
  log_dir_ = options_.log_dir.empty() ? default_log_dir(file_.file) : options_.log_dir;
  log_dir_ = fs::absolute(log_dir_);
  const fs::path exe_dir = options_.executable_dir.empty() ? own_executable_dir() : options_.executable_dir;

  // {launch_dir}: the launch file's own folder, so that its relative paths do not depend on where
  // cdcr-launch was started (as ros2 launch's ThisLaunchFileDir).
  std::map<std::string, std::string> vars{{"log_dir", log_dir_.string()},
                                          {"launch_dir", fs::absolute(file_.file).parent_path().lexically_normal().string()}};
  vars["recording"] = substitute(file_.recording, vars);

  for (const auto& [name, value] : file_.environment) env_[name] = substitute(value, vars);
  if (options_.domain_id) env_["CDCR_DOMAIN"] = std::to_string(*options_.domain_id);
  if (options_.clock) env_["CDCR_CLOCK"] = *options_.clock;
  if (options_.qos_file) env_["FASTRTPS_DEFAULT_PROFILES_FILE"] = *options_.qos_file;
  if (options_.qos_profile) env_["CDCR_QOS_PROFILE"] = *options_.qos_profile;
  if (options_.host_qos_file) env_["CDCR_QOS_HOST_FILE"] = *options_.host_qos_file;
  if (options_.security_dir) env_["CDCR_SECURITY_DIR"] = *options_.security_dir;
  if (options_.rt_priority) env_["CDCR_RT_PRIORITY"] = std::to_string(*options_.rt_priority);
  if (options_.log_level) env_["CDCR_LOG_LEVEL"] = *options_.log_level;
  if (options_.ros2_names) env_["CDCR_ROS2_NAMES"] = "1";

  const auto resolve = [&](const std::string& command, const std::string& key, bool& ok) {
    const auto path = resolve_executable(command, exe_dir);
    ok = path.has_value();
    if (!ok && !allow_unresolved) {
      throw LaunchFileError(file_.file, key,
                            "'" + command + "' not found in " + exe_dir.string() + " nor on PATH");
    }
    return ok ? path->string() : command;
  };

  for (const auto& entry : file_.processes) {
    Managed m;
    m.entry = &entry;
    m.argv.push_back(resolve(entry.command, entry.key + ".command", m.resolved));
    for (const auto& a : entry.args) m.argv.push_back(substitute(a, vars));
    m.log_file = log_dir_ / (entry.name + ".log");
    managed_.push_back(std::move(m));
  }
  for (const auto& step : file_.script) {
    std::vector<std::string> argv;
    bool ok = true;
    if (step.kind == ScriptStep::Kind::kRun) {
      argv.push_back(resolve(substitute(step.argv.front(), vars), step.key + ".run", ok));
      for (std::size_t i = 1; i < step.argv.size(); ++i) argv.push_back(substitute(step.argv[i], vars));
    }
    step_argv_.push_back(std::move(argv));
    step_resolved_.push_back(ok);
  }
}

void Launcher::describe(std::ostream& out) const {
  out << "launch file: " << file_.file.string() << "\nlog dir: " << log_dir_.string() << "\nenvironment:\n";
  for (const auto& [k, v] : env_) out << "  " << k << "=" << v << "\n";
  out << "processes:\n";
  for (const auto& m : managed_) {
    const ProcessEntry& e = *m.entry;
    out << "  " << e.name << ": " << join(m.argv) << (m.resolved ? "" : "   [NOT FOUND]")
        << "\n    restart " << (e.restart == RestartPolicy::kNever ? "never" : "on-failure");
    if (e.restart == RestartPolicy::kOnFailure) out << " (max " << e.max_restarts << ", delay " << e.delay_s << " s)";
    out << ", " << (e.required ? "required" : "optional");
    if (!e.ready.empty()) out << ", ready when its log says '" << e.ready << "'";
    out << ", log " << m.log_file.string() << "\n";
  }
  if (!file_.has_script) {
    out << "script: none (runs until SIGINT/SIGTERM)\n";
    return;
  }
  out << "script:\n";
  for (std::size_t i = 0; i < file_.script.size(); ++i) {
    const ScriptStep& s = file_.script[i];
    if (s.kind == ScriptStep::Kind::kRun) {
      out << "  " << i << ": run " << join(step_argv_[i]) << (step_resolved_[i] ? "" : "   [NOT FOUND]")
          << " (expect exit " << s.expect_exit << ", timeout " << s.timeout_s << " s)\n";
    } else {
      out << "  " << i << ": " << s.describe() << "\n";
    }
  }
}

Launcher::Managed& Launcher::managed(const std::string& name) {
  for (auto& m : managed_) {
    if (m.entry->name == name) return m;
  }
  throw std::logic_error("launch: no process " + name);   // the file's checks exclude this
}

void Launcher::log_tail(const Managed& m) const {
  const auto lines = tail_lines(m.log_file, options_.tail_lines);
  if (lines.empty()) {
    spdlog::error("  ({} is empty)", m.log_file.string());
    return;
  }
  spdlog::error("  last {} lines of {}:", lines.size(), m.log_file.string());
  for (const auto& line : lines) spdlog::error("  | {}", line);
}

void Launcher::print_progress(std::size_t step, std::chrono::steady_clock::duration running) {
  const Progress& p = *file_.progress;
  const double running_s = std::chrono::duration<double>(running).count();
  const auto lines = tail_lines(managed(p.process).log_file, 200);
  for (auto it = lines.rbegin(); it != lines.rend(); ++it) {
    if (it->find(p.match) == std::string::npos) continue;
    // Without the log line's own "[time] [name] [level] " prefix: the launcher's line has them.
    std::string_view text(*it);
    for (int field = 0; field < 3 && !text.empty() && text.front() == '['; ++field) {
      const std::size_t close = text.find("] ");
      if (close == std::string_view::npos) break;
      text.remove_prefix(close + 2);
    }
    spdlog::info("script step {} running for {:.0f} s; {}: {}", step, running_s, p.process, text);
    return;
  }
  spdlog::info("script step {} running for {:.0f} s ({} has logged no '{}' line yet)", step, running_s, p.process,
               p.match);
}

bool Launcher::start(Managed& m, bool wait_ready, const std::atomic<bool>& stop_requested) {
  const ProcessEntry& e = *m.entry;
  std::error_code ec;
  const std::uintmax_t offset = fs::exists(m.log_file, ec) ? fs::file_size(m.log_file, ec) : 0;
  ProcessSpec spec{e.name, m.argv, env_, m.log_file};
  try {
    m.id = group_.start(spec);
  } catch (const std::exception& ex) {
    spdlog::error("cannot start {}: {}", e.name, ex.what());
    return false;
  }
  m.handled = false;
  m.expected_exit = false;
  m.restart_at.reset();
  spdlog::info("started {} (pid {}): {}", e.name, group_.pid(*m.id), join(m.argv));
  if (!wait_ready || e.ready.empty()) return true;

  const auto deadline = Clock::now() + to_ms(e.ready_timeout_s);
  for (;;) {
    if (log_contains(m.log_file, offset, e.ready)) {
      spdlog::info("{} is ready", e.name);
      return true;
    }
    if (stop_requested.load()) return true;   // the caller sees the request and stops cleanly
    if (!group_.poll(*m.id).running()) {
      spdlog::error("{} ended ({}) before printing its ready line '{}'", e.name, group_.poll(*m.id).describe(),
                    e.ready);
      log_tail(m);
      m.handled = true;
      return false;
    }
    if (!check_processes()) return false;
    if (Clock::now() >= deadline) {
      spdlog::error("{} did not print its ready line '{}' within {} s", e.name, e.ready, e.ready_timeout_s);
      log_tail(m);
      return false;
    }
    std::this_thread::sleep_for(kMonitorPeriod);
  }
}

bool Launcher::check_processes() {
  const auto now = Clock::now();
  for (auto& m : managed_) {
    if (m.restart_at && now >= *m.restart_at) {
      ++m.restarts;
      spdlog::warn("restarting {} (restart {} of {})", m.entry->name, m.restarts, m.entry->max_restarts);
      const std::atomic<bool> no_stop{false};
      if (!start(m, false, no_stop)) {
        if (m.entry->required) return false;
      }
      continue;
    }
    if (!m.id || m.handled) continue;
    const ExitStatus s = group_.poll(*m.id);
    if (s.running()) continue;
    m.handled = true;
    const ProcessEntry& e = *m.entry;
    if (m.expected_exit) {
      spdlog::info("{} stopped ({})", e.name, s.describe());
      continue;
    }
    const bool failed = !s.success();
    if (e.restart == RestartPolicy::kOnFailure && failed && m.restarts < e.max_restarts) {
      spdlog::warn("{} (pid {}) ended unexpectedly: {}; restarting in {} s", e.name, group_.pid(*m.id),
                   s.describe(), e.delay_s);
      m.restart_at = now + to_ms(e.delay_s);
      continue;
    }
    if (e.required) {
      spdlog::error("required process {} (pid {}) ended unexpectedly: {}{}", e.name, group_.pid(*m.id), s.describe(),
                    e.restart == RestartPolicy::kOnFailure && failed ? " (no restarts left)" : "");
      log_tail(m);
      return false;
    }
    spdlog::warn("optional process {} (pid {}) ended: {}", e.name, group_.pid(*m.id), s.describe());
  }
  return true;
}

bool Launcher::run_step(const ScriptStep& step, std::size_t index, const std::atomic<bool>& stop_requested,
                        std::ostream& out) {
  // The file's progress line, every period while this step runs (a run or a sleep step).
  const auto started = Clock::now();
  auto next_progress = started + (file_.progress ? to_ms(file_.progress->period_s) : std::chrono::milliseconds(0));
  const auto progress_tick = [&] {
    if (!file_.progress || Clock::now() < next_progress) return;
    next_progress += to_ms(file_.progress->period_s);
    print_progress(index, Clock::now() - started);
  };
  switch (step.kind) {
    case ScriptStep::Kind::kRun: {
      const ProcessSpec spec{"script step " + std::to_string(index), step_argv_[index], env_, {}};
      for (int attempt = 1;; ++attempt) {
        spdlog::info("script step {}: run {}{}", index, join(step_argv_[index]),
                     step.attempts > 1 ? fmt::format(" (attempt {} of {})", attempt, step.attempts) : "");
        bool processes_ok = true;
        CommandResult r;
        try {
          r = run_command(spec, to_ms(step.timeout_s), [&] {
            processes_ok = check_processes();
            progress_tick();
            return processes_ok && !stop_requested.load();
          });
        } catch (const std::exception& ex) {
          spdlog::error("script step {} ({}) failed: {}", index, step.describe(), ex.what());
          return false;
        }
        out << r.output << std::flush;
        if (!processes_ok) {
          spdlog::error("script step {} ({}) aborted: a required process ended", index, step.describe());
          return false;
        }
        if (r.aborted) return true;   // stop requested: run() stops cleanly
        std::string failure;
        if (r.timed_out) {
          failure = fmt::format("no end within {} s", step.timeout_s);
        } else if (!(r.status.kind == ExitStatus::Kind::kExited && r.status.code == step.expect_exit)) {
          failure = fmt::format("{}, expected exit code {}", r.status.describe(), step.expect_exit);
        }
        if (failure.empty()) {
          spdlog::info("script step {} done: {} after {:.2f} s", index, r.status.describe(),
                       static_cast<double>(r.elapsed.count()) / 1000.0);
          return true;
        }
        if (attempt >= step.attempts) {
          spdlog::error("script step {} ({}) failed: {}{}", index, step.describe(), failure,
                        step.attempts > 1 ? fmt::format(" (attempt {} of {})", attempt, step.attempts) : "");
          return false;
        }
        spdlog::info("script step {}: {}; trying again in {} s", index, failure, step.retry_delay_s);
        const auto deadline = Clock::now() + to_ms(step.retry_delay_s);
        while (Clock::now() < deadline) {
          if (stop_requested.load()) return true;
          if (!check_processes()) return false;
          std::this_thread::sleep_for(kMonitorPeriod);
        }
      }
    }
    case ScriptStep::Kind::kSleep: {
      spdlog::info("script step {}: sleep {} s", index, step.sleep_s);
      const auto deadline = Clock::now() + to_ms(step.sleep_s);
      while (Clock::now() < deadline) {
        if (stop_requested.load()) return true;
        if (!check_processes()) return false;
        progress_tick();
        std::this_thread::sleep_for(kMonitorPeriod);
      }
      return true;
    }
    case ScriptStep::Kind::kKill: {
      Managed& m = managed(step.target);
      if (!m.id || !group_.signal(*m.id, step.signal)) {
        spdlog::error("script step {} ({}) failed: {} is not running", index, step.describe(), step.target);
        return false;
      }
      spdlog::info("script step {}: sent SIG{} to {} (pid {})", index, signal_name(step.signal), step.target,
                   group_.pid(*m.id));
      // Wait (up to the stop grace) for the end, so the step's effect is seen before the next step;
      // check_processes() then treats it as a crash (restart policy, required).
      group_.wait(*m.id, to_ms(options_.stop_grace_s.value_or(file_.stop_grace_s)));
      return check_processes();
    }
    case ScriptStep::Kind::kStart: {
      Managed& m = managed(step.target);
      if (m.id && group_.poll(*m.id).running()) {
        spdlog::error("script step {} ({}) failed: {} is already running", index, step.describe(), step.target);
        return false;
      }
      m.restart_at.reset();
      spdlog::info("script step {}: start {}", index, step.target);
      return start(m, true, stop_requested);
    }
    case ScriptStep::Kind::kStop: {
      Managed& m = managed(step.target);
      m.restart_at.reset();
      if (!m.id || !group_.poll(*m.id).running()) {
        spdlog::warn("script step {} ({}): {} is not running", index, step.describe(), step.target);
        return true;
      }
      m.expected_exit = true;
      const ExitStatus s = group_.stop(*m.id);
      m.handled = true;
      if (s.kind == ExitStatus::Kind::kSignaled && s.signal == SIGKILL) {
        spdlog::warn("script step {}: {} did not stop on SIGTERM within the grace period: killed", index, step.target);
      } else if (!s.success()) {
        spdlog::warn("script step {}: {} stopped with {}", index, step.target, s.describe());
        log_tail(m);
      } else {
        spdlog::info("script step {}: {} stopped ({})", index, step.target, s.describe());
      }
      return true;
    }
  }
  return false;
}

void Launcher::stop_everything() {
  std::size_t live = 0;
  for (auto& m : managed_) {
    m.restart_at.reset();
    if (m.id && group_.poll(*m.id).running()) {
      m.expected_exit = true;
      ++live;
    }
  }
  if (live > 0) spdlog::info("stopping {} process(es)", live);
  group_.stop_all();
  for (auto& m : managed_) {
    if (!m.id || m.handled) continue;
    m.handled = true;
    const ExitStatus s = group_.poll(*m.id);
    if (s.kind == ExitStatus::Kind::kSignaled && s.signal == SIGKILL) {
      spdlog::warn("{} did not stop on SIGTERM within the grace period: killed", m.entry->name);
    } else if (!s.success() && !(s.kind == ExitStatus::Kind::kSignaled && s.signal == SIGTERM)) {
      spdlog::warn("{} stopped with {}", m.entry->name, s.describe());
    } else {
      spdlog::debug("{} stopped ({})", m.entry->name, s.describe());
    }
  }
}

int Launcher::run(const std::atomic<bool>& stop_requested, std::ostream& out) {
  std::error_code ec;
  fs::create_directories(log_dir_, ec);
  if (ec) {
    spdlog::error("cannot create the log directory {}: {}", log_dir_.string(), ec.message());
    return kLaunchFailed;
  }
  spdlog::info("{}: {} process(es), logs in {}", file_.file.string(), managed_.size(), log_dir_.string());
  for (const auto& [k, v] : env_) spdlog::debug("environment {}={}", k, v);

  int result = kLaunchOk;
  for (auto& m : managed_) {
    if (stop_requested.load()) break;
    if (&m != &managed_.front()) {
      // One after the other (DDS Security's handshakes, docs/security.md); still stoppable.
      const auto gap_end = Clock::now() + to_ms(options_.start_gap_s.value_or(file_.start_gap_s));
      while (Clock::now() < gap_end && !stop_requested.load()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (!start(m, true, stop_requested)) {
      result = kLaunchFailed;
      break;
    }
  }
  if (result == kLaunchOk && !stop_requested.load()) {
    if (file_.has_script) {
      for (std::size_t i = 0; i < file_.script.size() && !stop_requested.load(); ++i) {
        if (!run_step(file_.script[i], i, stop_requested, out) || !check_processes()) {
          result = kLaunchFailed;
          break;
        }
      }
      if (result == kLaunchOk && !stop_requested.load()) spdlog::info("script done");
    } else {
      spdlog::info("running; SIGINT or SIGTERM stops everything");
      for (;;) {
        if (stop_requested.load()) break;
        if (!check_processes()) {
          result = kLaunchFailed;
          break;
        }
        bool anything_left = false;
        for (const auto& m : managed_) anything_left = anything_left || !m.handled || m.restart_at.has_value();
        if (!anything_left) {
          spdlog::info("every process has ended");
          break;
        }
        std::this_thread::sleep_for(kMonitorPeriod);
      }
    }
  }
  if (stop_requested.load()) spdlog::info("stop requested");
  stop_everything();
  spdlog::info("{} ({} process(es) left running)", result == kLaunchOk ? "done" : "FAILED", group_.running_count());
  return result;
}

}  // namespace cdcr::launch
