#pragma once
// The multi-process test harness: the real service executables started with cdcr::launch's
// ProcessGroup on a domain of their own (System), an observer of the control topics indexed by cycle
// (Observer), and a GoogleTest fixture (SystemTest) with the steps the tests share: start, wait for
// idle, run a trajectory, wait for the hold, check commands and torques, compare with the offline
// study. Used by tests/multiprocess, tests/multihost, tests/security.
//
// Executable paths come from compile definitions (CDCR_PLANT_EXE, ...) that tests/support/CMakeLists.txt
// sets on the library; an executable that is not built is nullptr, and REQUIRE_SERVICES skips.

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "services/node.hpp"
#include "services/participant.hpp"
#include "services/test/shm_tracker.hpp"
#include "services/topics.hpp"
#include "tools/launch/process_group.hpp"


namespace cdcr::test_harness {


namespace fs = std::filesystem;
using namespace std::chrono_literals;
using launch::CommandResult;
using launch::ExitStatus;
using launch::ProcessGroup;
using launch::ProcessSpec;
using Clock = std::chrono::steady_clock;

// The executables' paths ("" for one not built: then nullptr, and REQUIRE_SERVICES skips).
constexpr const char* exe_or_null(const char* path) { return path[0] != '\0' ? path : nullptr; }
inline constexpr const char* kPlantExe = exe_or_null(CDCR_PLANT_EXE);
inline constexpr const char* kBridgeExe = exe_or_null(CDCR_MOTOR_BRIDGE_EXE);
inline constexpr const char* kEstimatorExe = exe_or_null(CDCR_IMU_ESTIMATOR_EXE);
inline constexpr const char* kControllerExe = exe_or_null(CDCR_CONTROLLER_EXE);
inline constexpr const char* kSupervisorExe = exe_or_null(CDCR_SUPERVISOR_EXE);
inline constexpr const char* kRecorderExe = exe_or_null(CDCR_RECORDER_EXE);
inline constexpr const char* kSimExe = exe_or_null(CDCR_SIM_EXE);
inline constexpr const char* kLaunchExe = exe_or_null(CDCR_LAUNCH_EXE);

// Line-buffered stdout: the figures of a test killed by a timeout are not lost in a buffer.
inline const int kStdoutLineBuffered = std::setvbuf(stdout, nullptr, _IOLBF, 0);

// Lockstep runs start at this cycle (`run --at-cycle`), whenever the request came before it: the
// figures of a lockstep test are then the same on every run. Well after start-up: the client must
// connect and be answered before it (in lockstep the plant does not run ahead of the services;
// measured: answered by cycle 93-200, on a machine with a load average of 7-8 on 2 cores).
inline constexpr std::uint64_t kStartCycle = 1500;
// When the client came too late for kStartCycle (a secure client's matching can take a retry of 60 s,
// docs/security.md), the run starts this many cycles after the newest one seen instead (~10 s of a
// lockstep loop here), and its figures are then not the deterministic ones (printed).
inline constexpr std::uint64_t kLateStartLeadCycles = 5000;

inline constexpr double kOfflineFactor = 1.5;
inline constexpr double kTorqueLimit_Nm = 6.0;   // motor_bridge torque_limit_Nm default
// Rogue references carry this trajectory id so the observer keeps them out of the statistics.
inline constexpr std::uint32_t kRogueTrajectoryId = 0x7e57;
// A lockstep run can be slower than real time on a loaded machine: wall-time budget for one circle.
inline constexpr auto kRunBudget = 180s;   // a lockstep run takes 10-40 s here: fail in bounded time

inline const std::uint32_t kIdA = dds::controller_id_of("fnitsmc-a");
inline const std::uint32_t kIdB = dds::controller_id_of("ann-b");

inline double norm3(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

// ---- the observer: every sample of the interesting topics, by cycle ------------------------------

struct RefSample {
  std::array<double, 3> p_WT_m{};
  double t_s = 0;
  std::uint32_t segment = 0;
  std::uint32_t trajectory_id = 0;
};

struct CmdSample {
  std::uint32_t update_status = 0;
  std::uint32_t role = 0;
};

/// Reads the control topics with the recorder's deep-history profile (the test does not take part in
/// lockstep, so it must not lose samples while it is busy) and indexes them by cycle.
class Observer {
 public:
  /// `config`: e.g. with the security files of an identity allowed to read the control topics.
  explicit Observer(std::uint32_t domain,
                    const dds::ParticipantConfig& config = {std::string(dds::qos::kParticipantLocal), CDCR_QOS_FILE, {}, {}})
      : participant_(domain, config),
        motor_state_(participant_, dds::topics::kMotorState.name, dds::qos::kRecordReader),
        torque_(participant_, dds::topics::kMotorTorqueCmd.name, dds::qos::kRecordReader),
        truth_(participant_, dds::topics::kGroundTruth.name, dds::qos::kRecordReader),
        reference_(participant_, dds::topics::kReference.name, dds::qos::kRecordReader),
        tip_(participant_, dds::topics::kTipState.name, dds::qos::kRecordReader),
        cable_cmd_(participant_, dds::topics::kCableCmd, dds::qos::kRecordReader),
        status_(participant_, dds::topics::kSystemStatus),
        active_(participant_, dds::topics::kActiveController) {}

  dds::Participant& participant() { return participant_; }

  void poll() {
    msg::MotorState ms;
    while (motor_state_.take(ms) == dds::Result::kOk) {
      motor_state[ms.header().cycle()] = ms;
      newest_cycle = std::max(newest_cycle, ms.header().cycle());
    }
    msg::MotorTorqueCmd tc;
    while (torque_.take(tc) == dds::Result::kOk) torque[tc.header().cycle()] = tc;
    msg::GroundTruth gt;
    while (truth_.take(gt) == dds::Result::kOk) truth[gt.header().cycle()] = gt.p_WT_m();
    msg::Reference ref;
    while (reference_.take(ref) == dds::Result::kOk) {
      if (ref.trajectory_id() == kRogueTrajectoryId) continue;
      reference[ref.header().cycle()] = RefSample{ref.p_WT_m(), ref.t_s(), ref.segment(), ref.trajectory_id()};
    }
    msg::TipState tip;
    while (tip_.take(tip) == dds::Result::kOk) tip_flags[tip.header().cycle()] = tip.status_flags();
    msg::CableCmd cmd;
    while (cable_cmd_.take(cmd) == dds::Result::kOk) {
      cable_cmd[cmd.controller_id()][cmd.header().cycle()] = CmdSample{cmd.update_status(), cmd.role()};
    }
    msg::SystemStatus st;
    while (status_.take(st) == dds::Result::kOk) {
      status = st;
      have_status = true;
    }
    msg::ActiveController ac;
    while (active_.take(ac) == dds::Result::kOk) active.push_back(ac);
  }

  /// Polls until `condition` holds or `timeout` passes.
  bool wait_for(const std::function<bool()>& condition, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      poll();
      if (condition()) return true;
      if (Clock::now() >= deadline) return false;
      std::this_thread::sleep_for(5ms);
    }
  }

  bool in_state(std::uint32_t state) const { return have_status && status.state() == state; }

  /// |reference - truth| in cm for every cycle in [from, to] that has both and is on the track segment.
  std::map<std::uint64_t, double> track_errors_cm(std::uint64_t from = 0,
                                                  std::uint64_t to = std::numeric_limits<std::uint64_t>::max()) const {
    std::map<std::uint64_t, double> errors;
    for (auto it = reference.lower_bound(from); it != reference.end() && it->first <= to; ++it) {
      if (it->second.segment != msg::SEGMENT_TRACK) continue;
      const auto gt = truth.find(it->first);
      if (gt != truth.end()) errors[it->first] = 100.0 * norm3(it->second.p_WT_m, gt->second);
    }
    return errors;
  }

  /// Cycles of the track segment (first, last), if any.
  std::optional<std::pair<std::uint64_t, std::uint64_t>> track_cycles() const {
    std::optional<std::pair<std::uint64_t, std::uint64_t>> range;
    for (const auto& [cycle, ref] : reference) {
      if (ref.segment != msg::SEGMENT_TRACK) continue;
      if (!range) range = std::make_pair(cycle, cycle);
      range->second = cycle;
    }
    return range;
  }

  std::map<std::uint64_t, msg::MotorState> motor_state;
  std::map<std::uint64_t, msg::MotorTorqueCmd> torque;
  std::map<std::uint64_t, std::array<double, 3>> truth;
  std::map<std::uint64_t, RefSample> reference;
  std::map<std::uint64_t, std::uint32_t> tip_flags;
  std::map<std::uint32_t, std::map<std::uint64_t, CmdSample>> cable_cmd;
  std::vector<msg::ActiveController> active;
  msg::SystemStatus status;
  bool have_status = false;
  std::uint64_t newest_cycle = 0;

 private:
  dds::Participant participant_;
  dds::Reader<msg::MotorState> motor_state_;
  dds::Reader<msg::MotorTorqueCmd> torque_;
  dds::Reader<msg::GroundTruth> truth_;
  dds::Reader<msg::Reference> reference_;
  dds::Reader<msg::TipState> tip_;
  dds::Reader<msg::CableCmd> cable_cmd_;
  dds::Reader<msg::SystemStatus> status_;
  dds::Reader<msg::ActiveController> active_;
};

struct Stats {
  double mean = 0;
  double max = 0;
  std::size_t n = 0;
};
/// Mean, max and count of `values` with keys in [from, to].
Stats stats(const std::map<std::uint64_t, double>& values, std::uint64_t from = 0,
            std::uint64_t to = std::numeric_limits<std::uint64_t>::max());

/// How many rows of each header.cycle a recorded table holds (recording::Table; none for nullptr).
template <class Table>
std::map<std::uint64_t, int> cycle_counts(const Table* table) {
  std::map<std::uint64_t, int> counts;
  if (table == nullptr) return counts;
  const std::size_t col = table->column("header.cycle");
  for (std::size_t r = 0; r < table->rows(); ++r) ++counts[table->unsigned_integer(r, col)];
  return counts;
}
/// The cycles of [from, to] missing from `counts`, and those recorded more than once.
struct CycleCoverage {
  std::size_t missing = 0;
  std::size_t twice = 0;
};
inline CycleCoverage coverage(const std::map<std::uint64_t, int>& counts, std::uint64_t from, std::uint64_t to) {
  CycleCoverage c;
  for (std::uint64_t k = from; k <= to; ++k) {
    const auto it = counts.find(k);
    c.missing += it == counts.end() ? 1 : 0;
    c.twice += it != counts.end() && it->second > 1 ? 1 : 0;
  }
  return c;
}

// ---- the system under test -------------------------------------------------------------------------

/// The service processes of one test, on one domain, with per-process logs kept under the build
/// directory (tests/multiprocess-logs/<test>/) for the post-mortem.
class System {
 public:
  System(std::uint32_t domain, std::string clock, fs::path log_dir)
      : domain_(domain), clock_(std::move(clock)), log_dir_(std::move(log_dir)), group_(5000ms) {
    std::error_code ec;
    fs::remove_all(log_dir_, ec);
    fs::create_directories(log_dir_);
  }

  /// The environment of every process: domain, clock, QoS file and profile, plus set_env()'s.
  std::map<std::string, std::string> env() const {
    std::map<std::string, std::string> e{{"CDCR_DOMAIN", std::to_string(domain_)},
                                         {"CDCR_CLOCK", clock_},
                                         {"FASTRTPS_DEFAULT_PROFILES_FILE", CDCR_QOS_FILE},
                                         {"CDCR_QOS_PROFILE", "cdcr_local_udp"}};
    for (const auto& [key, value] : extra_env_) e[key] = value;
    return e;
  }
  /// Adds (or overrides) a variable for every process started from now on (e.g. CDCR_SECURITY_DIR,
  /// CDCR_QOS_HOST_FILE, CDCR_QOS_PROFILE).
  void set_env(const std::string& key, const std::string& value) { extra_env_[key] = value; }

  /// What one process gets beyond the common environment.
  struct Extra {
    std::map<std::string, std::string> env;   ///< e.g. CDCR_IDENTITY
    std::vector<std::string> prefix;          ///< run through this, e.g. {"ip", "netns", "exec", "rig"}
  };
  /// Per-process extras by process name, for every start() from now on (start_default's too): e.g.
  /// the identity of each service, or the network namespace of its host. Merged under start()'s own.
  void set_extra_for(std::function<Extra(const std::string& name)> extra_for) { extra_for_ = std::move(extra_for); }

  void start(const std::string& name, const char* exe, std::vector<std::string> args = {}, const Extra& extra = {}) {
    const Extra common = extra_for_ ? extra_for_(name) : Extra{};
    std::vector<std::string> argv = extra.prefix.empty() ? common.prefix : extra.prefix;
    argv.push_back(exe);
    argv.insert(argv.end(), args.begin(), args.end());
    std::map<std::string, std::string> e = env();
    for (const auto& [key, value] : common.env) e[key] = value;
    for (const auto& [key, value] : extra.env) e[key] = value;
    ids_[name] = group_.start(ProcessSpec{name, argv, e, log_dir_ / (name + ".log")});
    exes_.insert(exe);
    if (start_gap_.count() > 0) std::this_thread::sleep_for(start_gap_);
  }
  /// A pause after every start() from now on (tests/security: with DDS Security, Fast DDS 2.9.1
  /// sometimes never matches a pair of services that authenticate at the same time on a loaded host).
  void set_start_gap(std::chrono::milliseconds gap) { start_gap_ = gap; }

  /// plant, motor bridge, estimator, fnitsmc-a (fnitsmc), ann-b (ann-fnitsmc), supervisor serve;
  /// `by_hand`: exactly the "started by hand" line, no option beyond --id/--algorithm/serve.
  /// `deterministic` (lockstep, tests without a dead process): every service with
  /// deploy/launch/lockstep_deterministic.yaml, so the plant waits for both controllers before cycle 1
  /// and no service gives up on a cycle because the machine is loaded: the run's figures are the
  /// same every time. Tests that kill a process keep the default (short) timeouts.
  void start_default(bool by_hand = false, bool deterministic = false) {
    std::vector<std::string> config;
    if (deterministic) config = {"--config", (fs::path(CDCR_SOURCE_DIR) / "deploy/launch/lockstep_deterministic.yaml").string()};
    const auto with_config = [&](std::vector<std::string> args) {
      args.insert(args.end(), config.begin(), config.end());
      return args;
    };
    start("plant", kPlantExe, config);
    start("motor_bridge", kBridgeExe, config);
    start("imu_estimator", kEstimatorExe, config);
    start("fnitsmc-a", kControllerExe, with_config({"--id", "fnitsmc-a", "--algorithm", "fnitsmc"}));
    start("ann-b", kControllerExe, with_config({"--id", "ann-b", "--algorithm", "ann-fnitsmc"}));
    // Named: "the first controller seen" would depend on start-up timing.
    if (by_hand) {
      start("supervisor", kSupervisorExe, {"serve"});
    } else {
      start("supervisor", kSupervisorExe, {"serve", "--active", "fnitsmc-a", "--standby", "ann-b"});
    }
  }

  ProcessGroup& group() { return group_; }
  ProcessGroup::Id id(const std::string& name) const { return ids_.at(name); }
  pid_t pid(const std::string& name) const { return group_.pid(ids_.at(name)); }

  /// A supervisor client command (cdcr-supervisor ARGS), observer polled meanwhile.
  CommandResult client(const std::vector<std::string>& args, std::chrono::milliseconds timeout, Observer* obs) {
    std::vector<std::string> argv{kSupervisorExe};
    argv.insert(argv.end(), args.begin(), args.end());
    std::string text = "cdcr-supervisor";
    for (const auto& a : args) text += " " + a;
    for (int attempt = 1;; ++attempt) {
      CommandResult r = launch::run_command(ProcessSpec{text, argv, env(), {}}, timeout, [obs] {
        if (obs != nullptr) obs->poll();
        return true;
      });
      std::printf("[ client  ] %s -> %s\n%s", text.c_str(), r.status.describe().c_str(), r.output.c_str());
      const bool no_answer = r.status.kind == launch::ExitStatus::Kind::kExited && r.status.code == cdcr::exit_code::kNoAnswer;
      if (!no_answer || attempt >= client_attempts_) return r;
      std::printf("[ attempt ] client attempt %d of %d got no answer: again, with a new participant\n", attempt,
                  client_attempts_);
    }
  }
  /// Client commands that get no answer at all (exit 3) are run again, up to `attempts` in all. With
  /// DDS Security, Fast DDS 2.9.1 sometimes never matches a new participant with a running one
  /// (docs/security.md); each attempt is a new client participant.
  void set_client_attempts(int attempts) { client_attempts_ = attempts; }

  /// Every process still running (for diagnostics: which one died, with its log's end).
  std::string report() {
    std::ostringstream os;
    for (const auto& [name, id] : ids_) {
      const ExitStatus s = group_.poll(id);
      os << name << " (pid " << group_.pid(id) << "): " << s.describe() << "\n";
      if (!s.running()) {
        for (const auto& line : launch::tail_lines(log_dir_ / (name + ".log"), 15)) os << "  | " << line << "\n";
      }
    }
    return os.str();
  }
  /// Where the processes' logs go (this test's folder of build/multiprocess-logs).
  const fs::path& log_dir() const noexcept { return log_dir_; }
  std::string log_tail(const std::string& name, std::size_t lines = 30) const {
    std::string text;
    for (const auto& line : launch::tail_lines(log_dir_ / (name + ".log"), lines)) text += "  | " + line + "\n";
    return text;
  }
  /// Lines of `service`'s log saying it dropped a sample of a second writer of the one-writer
  /// `topic` (services/endpoint.cpp, ReaderCore::from_the_writer).
  std::size_t foreign_drops_logged(const std::string& service, const std::string& topic) const {
    return lines_logged(service, topic + ": a sample of a second writer dropped");
  }
  /// Times `text` occurs in `service`'s log.
  std::size_t lines_logged(const std::string& service, const std::string& text) const {
    const std::string log = log_tail(service, 1'000'000);
    std::size_t n = 0;
    for (std::size_t at = log.find(text); at != std::string::npos; at = log.find(text, at + 1)) ++n;
    return n;
  }

  /// Records the shared-memory files of every live child.
  void track(dds::test::ShmTracker& shm) {
    for (const auto& [name, id] : ids_) {
      if (group_.poll(id).running()) shm.track(group_.pid(id));
    }
  }

  /// SIGTERM to all, grace, SIGKILL; returns the names of processes that needed the SIGKILL or did
  /// not exit with 0 / by the SIGTERM.
  std::vector<std::string> stop_all() {
    std::set<std::string> was_running;
    for (const auto& [name, id] : ids_) {
      if (group_.poll(id).running()) was_running.insert(name);
    }
    group_.stop_all();
    std::vector<std::string> unclean;
    for (const auto& name : was_running) {
      const ExitStatus s = group_.poll(ids_.at(name));
      if (!s.success()) unclean.push_back(name + " (" + s.describe() + ")");
    }
    return unclean;
  }

  const std::set<std::string>& executables() const { return exes_; }
  std::uint32_t domain() const { return domain_; }

 private:
  std::uint32_t domain_;
  std::string clock_;
  fs::path log_dir_;
  ProcessGroup group_;
  std::map<std::string, ProcessGroup::Id> ids_;
  std::set<std::string> exes_;
  std::map<std::string, std::string> extra_env_;
  std::function<Extra(const std::string&)> extra_for_;
  std::chrono::milliseconds start_gap_{0};
  int client_attempts_ = 1;
};

/// Live processes running one of `exes` with CDCR_DOMAIN=domain in their environment.
std::vector<std::string> leftover_processes(const std::set<std::string>& exes, std::uint32_t domain);

/// `dir` as working directory while alive.
class ScopedCwd {
 public:
  explicit ScopedCwd(const fs::path& dir) : previous_(fs::current_path()) { fs::current_path(dir); }
  ~ScopedCwd() {
    std::error_code ec;
    fs::current_path(previous_, ec);
  }
  ScopedCwd(const ScopedCwd&) = delete;
  ScopedCwd& operator=(const ScopedCwd&) = delete;

 private:
  fs::path previous_;
};

/// The source tree as working directory while alive (for command lines that name files relative to it).
class SourceDirCwd : public ScopedCwd {
 public:
  SourceDirCwd() : ScopedCwd(CDCR_SOURCE_DIR) {}
};

/// The offline study's figures for `algorithm` on `trajectory` (water, estimate feedback, 1 kHz): the
/// reference a distributed run is compared with. Empty when cdcr::study is not built.
struct OfflineResult {
  double mean_cm = 0;
  double peak_cm = 0;
};
std::optional<OfflineResult> offline_reference(const std::string& algorithm, const std::string& trajectory);

/// The words of `argv` joined by spaces (for logs).
std::string describe(const std::vector<std::string>& argv);
/// Runs a short command to completion (argv[0] looked up in PATH; exit code 127 and a message if it
/// is not there); stdout and stderr in the result's output.
launch::CommandResult run_tool(const std::vector<std::string>& argv, std::chrono::milliseconds timeout = 20s);
/// The whole content of `file` (empty if it cannot be read).
std::string file_text(const fs::path& file);

// ---- the fixture -----------------------------------------------------------------------------------

class SystemTest : public ::testing::Test {
 protected:
  /// Skips the test unless every executable in `exes` was built.
  bool have(std::initializer_list<const char*> exes) {
    for (const char* e : exes) {
      if (e == nullptr) return false;
    }
    return true;
  }

  /// A System on `domain` with `clock` and the test's observer (`observer_config`: its participant).
  void start_system(std::uint32_t domain, const std::string& clock,
                    const dds::ParticipantConfig& observer_config = {std::string(dds::qos::kParticipantLocal),
                                                                     CDCR_QOS_FILE, {}, {}}) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const fs::path logs = fs::path(CDCR_MP_LOG_DIR) / info->name();
    system_ = std::make_unique<System>(domain, clock, logs);
    lockstep_ = clock == "lockstep";
    observer_ = std::make_unique<Observer>(domain, observer_config);
    shm_.track(::getpid());
    std::printf("[ logs    ] %s\n", logs.c_str());
  }

  void TearDown() override {
    if (!system_) return;
    if (HasFailure()) std::printf("[ state   ]\n%s", system_->report().c_str());
    const auto unclean = system_->stop_all();
    for (const auto& u : unclean) ADD_FAILURE() << "did not stop cleanly on SIGTERM: " << u;
    if (observer_) shm_.track(::getpid());
    observer_.reset();   // our participant's files must go too
    const auto procs = leftover_processes(system_->executables(), system_->domain());
    EXPECT_TRUE(procs.empty()) << "leftover process: " << procs.front();
    if (killed_) {
      // A SIGKILLed participant cannot unlink its files (services/test explains which): clean as an
      // operator would, then nothing may remain.
      [[maybe_unused]] const int rc = std::system("fastdds shm clean > /dev/null 2>&1");
      const std::size_t removed = shm_.remove_leftovers();
      std::printf("[ figures ] shared-memory files left by the SIGKILL and removed by the test: %zu\n", removed);
    }
    const auto left = shm_.leftovers();
    EXPECT_TRUE(left.empty()) << left.size() << " Fast DDS file(s) left in /dev/shm, e.g. " << left.front();
    shm_.remove_leftovers();   // do not let one failure poison the next test
  }

  /// Waits (polling) until the supervisor says idle, via its client `wait` command.
  void wait_idle() {
    ASSERT_TRUE(system_->client({"wait", "--state", "idle", "--timeout-s", "60"}, 70s, observer_.get()).status.success())
        << system_->report();
  }

  /// `run circle` (once the estimator's estimate is valid: the supervisor refuses before), then waits
  /// until the track segment reached `t_s` (trajectory time).
  void run_circle_until(double t_s, bool fault_ends_wait = false) { run_until("circle", t_s, {}, fault_ends_wait); }
  /// `run TRAJECTORY` (in lockstep `--at-cycle kStartCycle`), then waits until its track reaches `t_s`
  /// (or, with `fault_ends_wait`, until the system faults: a wall-clock test's overload outcome).
  void run_until(const std::string& trajectory, double t_s, std::vector<std::string> extra = {},
                 bool fault_ends_wait = false) {
    ASSERT_TRUE(observer_->wait_for(
        [&] {
          return std::any_of(observer_->tip_flags.begin(), observer_->tip_flags.end(),
                             [](const auto& kv) { return (kv.second & msg::TIP_VALID) != 0; });
        },
        60s))
        << "no valid tip_state\n"
        << system_->report();
    // The observer saw a valid tip_state; the supervisor may see its first one a moment later and
    // refuses the run until then: asked again (a new start cycle each time), 10 times at most.
    std::uint64_t cycle_at_request = 0;
    for (int attempt = 1;; ++attempt) {
      std::vector<std::string> args{"run", trajectory, "--timeout-s", "20"};
      if (lockstep_) {
        observer_->poll();
        start_cycle_ = kStartCycle;
        if (observer_->newest_cycle + kLateStartLeadCycles / 10 >= kStartCycle) {
          start_cycle_ = observer_->newest_cycle + kLateStartLeadCycles;
          std::printf("[ note    ] the loop is at cycle %llu already: the run starts at cycle %llu, not %llu (figures "
                      "not the deterministic ones)\n",
                      static_cast<unsigned long long>(observer_->newest_cycle),
                      static_cast<unsigned long long>(start_cycle_), static_cast<unsigned long long>(kStartCycle));
        }
        args.push_back("--at-cycle");
        args.push_back(std::to_string(start_cycle_));
      }
      args.insert(args.end(), extra.begin(), extra.end());
      cycle_at_request = observer_->newest_cycle;
      const CommandResult r = system_->client(args, 30s, observer_.get());
      if (r.status.success()) break;
      const bool no_tip_yet = r.output.find("no valid cdcr/tip_state") != std::string::npos ||
                              r.output.find("no cdcr/motor_state from the motor bridge yet") != std::string::npos;
      ASSERT_TRUE(no_tip_yet && attempt < 10) << "run refused\n" << system_->report();
      observer_->wait_for([] { return false; }, 500ms);   // keeps polling while it waits
    }
    std::printf("[ figures ] run requested at cycle >= %llu, answered by cycle %llu\n",
                static_cast<unsigned long long>(cycle_at_request),
                static_cast<unsigned long long>(observer_->newest_cycle));
    ASSERT_TRUE(observer_->wait_for(
        [&] {
          system_->track(shm_);
          if (fault_ends_wait && observer_->in_state(msg::SYSTEM_FAULT)) return true;
          return observer_->have_status && observer_->status.segment() == msg::SEGMENT_TRACK &&
                 observer_->status.trajectory_time_s() >= t_s;
        },
        kRunBudget))
        << "the track segment did not reach " << t_s << " s\n"
        << system_->report();
  }

  /// Waits for the hold at the trajectory's end; a fault or e-stop on the way fails at once.
  void wait_hold() {
    ASSERT_TRUE(observer_->wait_for(
        [&] {
          return observer_->in_state(msg::SYSTEM_HOLD) || observer_->in_state(msg::SYSTEM_FAULT) ||
                 observer_->in_state(msg::SYSTEM_ESTOP);
        },
        kRunBudget))
        << "no hold at the end of the trajectory\n"
        << system_->report();
    ASSERT_TRUE(observer_->in_state(msg::SYSTEM_HOLD))
        << "the supervisor went to state " << observer_->status.state() << " instead of hold: "
        << dds::field_view(observer_->status.last_event()) << "\n"
        << system_->report();
  }

  /// The torque commands of cycles [from, to] the test received that did not come from a controller
  /// (failsafe, e-stop), and how many of the cycles the test did not receive at all. The test does not
  /// take part in lockstep: on a loaded machine its participant misses samples (KEEP_LAST 1 writers,
  /// a full shared-memory port), so absence is reported, and the bridge's own counters
  /// (cycles_without_command_total) are the authority on commands the bridge missed.
  struct CommandCheck {
    std::vector<std::uint64_t> not_from_controller;
    std::uint64_t unobserved = 0;
  };
  CommandCheck check_commands(std::uint64_t from, std::uint64_t to) {
    CommandCheck c;
    for (std::uint64_t k = from; k <= to; ++k) {
      const auto it = observer_->torque.find(k);
      if (it == observer_->torque.end()) {
        ++c.unobserved;
      } else if (it->second.source_controller_id() == 0 || it->second.bridge_mode() != msg::BRIDGE_APPLYING) {
        c.not_from_controller.push_back(k);
      }
    }
    std::printf("[ figures ] cycles %llu..%llu: %llu torque commands not received by the test (%.1f %%)\n",
                static_cast<unsigned long long>(from), static_cast<unsigned long long>(to),
                static_cast<unsigned long long>(c.unobserved),
                100.0 * static_cast<double>(c.unobserved) / static_cast<double>(to - from + 1));
    return c;
  }

  /// The newest motor_state the test received at or before cycle k (the bridge's counters).
  const msg::MotorState& motor_state_at(std::uint64_t k) const {
    auto it = observer_->motor_state.upper_bound(k);
    if (it == observer_->motor_state.begin()) throw std::runtime_error("no motor_state up to cycle " + std::to_string(k));
    return std::prev(it)->second;
  }

  void expect_torques_sane() {
    std::size_t bad = 0;
    for (const auto& [k, cmd] : observer_->torque) {
      for (const double t : cmd.torque_Nm()) {
        if (!std::isfinite(t) || std::abs(t) > kTorqueLimit_Nm + 1e-9) ++bad;
      }
    }
    EXPECT_EQ(bad, 0u) << "torque commands non-finite or beyond " << kTorqueLimit_Nm << " N m";
  }

  void expect_tracks_like_offline(std::uint32_t domain, const std::string& trajectory) {
    start_system(domain, "lockstep");
    system_->start_default(/*by_hand=*/false, /*deterministic=*/true);
    wait_idle();
    run_until(trajectory, 0.0);
    if (HasFatalFailure()) return;
    // The run started at the planned cycle: the approach (6 s) from start_cycle_, the track after it.
    const std::uint64_t s0 = start_cycle_;
    for (const auto& [k, segment] : {std::pair{s0 - 1, msg::SEGMENT_NONE}, std::pair{s0, msg::SEGMENT_APPROACH},
                                     std::pair{s0 + 5999, msg::SEGMENT_APPROACH},
                                     std::pair{s0 + 6000, msg::SEGMENT_TRACK}}) {
      if (observer_->reference.contains(k)) {
        EXPECT_EQ(observer_->reference.at(k).segment, segment) << "cycle " << k;
      }
    }
    wait_hold();
    if (HasFatalFailure()) return;
    expect_track_like_offline("lockstep", trajectory);
  }

  /// After the hold: the track segment's mean error (reference vs ground truth, fnitsmc, estimate
  /// feedback) within kOfflineFactor of the offline study's, every track cycle commanded by the active
  /// controller (the test's view and the bridge's counter), torques sane. `label` names the run in the
  /// printed figures.
  void expect_track_like_offline(const std::string& label, const std::string& trajectory) {
    observer_->poll();
    const auto range = observer_->track_cycles();
    ASSERT_TRUE(range.has_value());
    const Stats e = stats(observer_->track_errors_cm());
    std::printf("[ figures ] %s %s, fnitsmc, estimate feedback: mean %.4f cm, peak %.4f cm over %zu cycles "
                "(%llu..%llu)\n",
                label.c_str(), trajectory.c_str(), e.mean, e.max, e.n, static_cast<unsigned long long>(range->first),
                static_cast<unsigned long long>(range->second));
    // The statistics cover most of the track (the test may miss samples, see check_commands).
    EXPECT_GE(static_cast<double>(e.n), 0.5 * static_cast<double>(range->second - range->first + 1));
    // Every track cycle had a command from the active controller: the bridge's counter, and every
    // command the test received.
    const auto check = check_commands(range->first, range->second);
    EXPECT_TRUE(check.not_from_controller.empty()) << check.not_from_controller.size()
                                                   << " track cycles without a controller command, first "
                                                   << check.not_from_controller.front();
    EXPECT_EQ(motor_state_at(range->second).cycles_without_command_total(),
              motor_state_at(range->first).cycles_without_command_total());
    expect_torques_sane();
    EXPECT_TRUE(std::isfinite(e.mean));
    const std::optional<OfflineResult> offline = offline_reference("fnitsmc", trajectory);
    if (!offline) GTEST_SKIP() << "cdcr::study not built: the numeric comparison with the offline study is left out";
    std::printf("[ figures ] offline fnitsmc %s water estimate 1 kHz: mean %.4f cm, peak %.4f cm; %s/offline "
                "mean %.3f\n",
                trajectory.c_str(), offline->mean_cm, offline->peak_cm, label.c_str(), e.mean / offline->mean_cm);
    EXPECT_LE(e.mean, kOfflineFactor * offline->mean_cm);
  }
  std::unique_ptr<System> system_;
  std::unique_ptr<Observer> observer_;
  dds::test::ShmTracker shm_;
  bool killed_ = false;
  bool lockstep_ = false;
  std::uint64_t start_cycle_ = kStartCycle;   // the lockstep run's --at-cycle (run_until)
};

#define REQUIRE_SERVICES(...)                                                        \
  do {                                                                               \
    if (!have({__VA_ARGS__})) GTEST_SKIP() << "a service executable is not built yet"; \
  } while (false)

}  // namespace cdcr::test_harness
