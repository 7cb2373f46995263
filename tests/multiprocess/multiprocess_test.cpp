// Multi-process tests of issue 3 ("Done when"): the real service executables, each test on its own
// DDS domain (40-59), observed from the test process with the services/ readers.
//
// Documented bounds (provisional until the lead calibrates them on full runs; every figure is printed
// as "[ figures ]" so the calibration needs no re-run):
//   kFallbackCycles        cycles from the kill -9 of the active controller (newest cycle the test
//                          had seen) to the first torque command from the standby: the bridge's
//                          fallback_after_cycles (3) plus the cycles in flight.
//   kSwitchJumpFactor      a switch's torque step, per motor, is at most this times the largest
//                          per-cycle step of the kWindow cycles before it, plus kSwitchJumpFloor_Nm.
//   kEventPeakBound_cm     the tracking error after an event (switch, fallback, rogue samples) stays
//                          below this (see its definition).
//   kOfflineFactor         mean tracking error (track segment) within this factor of the offline
//                          study's result for the same controller, trajectory and feedback.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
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

#ifdef CDCR_HAVE_STUDY
#include "tools/sim/closed_loop.hpp"
#include "tools/sim/study_config.hpp"
#endif

namespace cdcr::multiprocess {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using launch::CommandResult;
using launch::ExitStatus;
using launch::ProcessGroup;
using launch::ProcessSpec;
using Clock = std::chrono::steady_clock;

#ifdef CDCR_PLANT_EXE
constexpr const char* kPlantExe = CDCR_PLANT_EXE;
#else
constexpr const char* kPlantExe = nullptr;
#endif
#ifdef CDCR_MOTOR_BRIDGE_EXE
constexpr const char* kBridgeExe = CDCR_MOTOR_BRIDGE_EXE;
#else
constexpr const char* kBridgeExe = nullptr;
#endif
#ifdef CDCR_IMU_ESTIMATOR_EXE
constexpr const char* kEstimatorExe = CDCR_IMU_ESTIMATOR_EXE;
#else
constexpr const char* kEstimatorExe = nullptr;
#endif
#ifdef CDCR_CONTROLLER_EXE
constexpr const char* kControllerExe = CDCR_CONTROLLER_EXE;
#else
constexpr const char* kControllerExe = nullptr;
#endif
#ifdef CDCR_SUPERVISOR_EXE
constexpr const char* kSupervisorExe = CDCR_SUPERVISOR_EXE;
#else
constexpr const char* kSupervisorExe = nullptr;
#endif
#ifdef CDCR_RECORDER_EXE
constexpr const char* kRecorderExe = CDCR_RECORDER_EXE;
#else
constexpr const char* kRecorderExe = nullptr;
#endif
#ifdef CDCR_SIM_EXE
constexpr const char* kSimExe = CDCR_SIM_EXE;
#else
constexpr const char* kSimExe = nullptr;
#endif
#ifdef CDCR_LAUNCH_EXE
constexpr const char* kLaunchExe = CDCR_LAUNCH_EXE;
#else
constexpr const char* kLaunchExe = nullptr;
#endif

// Line-buffered stdout: the figures of a test killed by a timeout are not lost in a buffer.
const int kStdoutLineBuffered = std::setvbuf(stdout, nullptr, _IOLBF, 0);

constexpr std::uint64_t kFallbackCycles = 10;
constexpr double kSwitchJumpFactor = 3.0;
constexpr double kSwitchJumpFloor_Nm = 0.01;
// The tracking error after an event (switch, fallback, rogue samples) stays below this: 1.5 x the
// offline study's ANN-FNITSMC circle peak under estimate feedback at 1 kHz in water (5.17 cm,
// docs/study.md). An absolute bound: the error varies along the circle (peak 5.5 cm in a clean
// lockstep run), so a comparison with the cycles just before the event says little.
constexpr double kEventPeakBound_cm = 7.75;
constexpr double kOfflineFactor = 1.5;
constexpr std::uint64_t kWindow = 500;
constexpr double kTorqueLimit_Nm = 6.0;   // motor_bridge torque_limit_Nm default
// Rogue references carry this trajectory id so the observer keeps them out of the statistics.
constexpr std::uint32_t kRogueTrajectoryId = 0x7e57;
// A lockstep run can be slower than real time on a loaded machine: wall-time budget for one circle.
constexpr auto kRunBudget = 600s;

const std::uint32_t kIdA = dds::controller_id_of("fnitsmc-a");
const std::uint32_t kIdB = dds::controller_id_of("ann-b");

double norm3(const std::array<double, 3>& a, const std::array<double, 3>& b) {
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
  Observer(std::uint32_t domain)
      : participant_(domain, std::string(dds::qos::kParticipantLocal), CDCR_QOS_FILE),
        motor_state_(participant_, dds::topics::kMotorState.name, dds::qos::kRecordReader),
        torque_(participant_, dds::topics::kMotorTorqueCmd.name, dds::qos::kRecordReader),
        truth_(participant_, dds::topics::kGroundTruth.name, dds::qos::kRecordReader),
        reference_(participant_, dds::topics::kReference.name, dds::qos::kRecordReader),
        tip_(participant_, dds::topics::kTipState.name, dds::qos::kRecordReader),
        cable_cmd_(participant_, dds::topics::kCableCmd.name, dds::qos::kRecordReader),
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
Stats stats(const std::map<std::uint64_t, double>& values, std::uint64_t from = 0,
            std::uint64_t to = std::numeric_limits<std::uint64_t>::max()) {
  Stats s;
  double sum = 0;
  for (auto it = values.lower_bound(from); it != values.end() && it->first <= to; ++it) {
    sum += it->second;
    s.max = std::max(s.max, it->second);
    ++s.n;
  }
  s.mean = s.n > 0 ? sum / static_cast<double>(s.n) : 0.0;
  return s;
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

  std::map<std::string, std::string> env() const {
    return {{"CDCR_DOMAIN", std::to_string(domain_)},
            {"CDCR_CLOCK", clock_},
            {"FASTRTPS_DEFAULT_PROFILES_FILE", CDCR_QOS_FILE},
            {"CDCR_QOS_PROFILE", "cdcr_local"}};
  }

  void start(const std::string& name, const char* exe, std::vector<std::string> args = {}) {
    std::vector<std::string> argv{exe};
    argv.insert(argv.end(), args.begin(), args.end());
    ids_[name] = group_.start(ProcessSpec{name, argv, env(), log_dir_ / (name + ".log")});
    exes_.insert(exe);
  }

  /// plant, motor bridge, estimator, fnitsmc-a (fnitsmc), ann-b (ann-fnitsmc), supervisor serve;
  /// `by_hand`: exactly the "started by hand" line, no option beyond --id/--algorithm/serve.
  void start_default(bool by_hand = false) {
    start("plant", kPlantExe);
    start("motor_bridge", kBridgeExe);
    start("imu_estimator", kEstimatorExe);
    start("fnitsmc-a", kControllerExe, {"--id", "fnitsmc-a", "--algorithm", "fnitsmc"});
    start("ann-b", kControllerExe, {"--id", "ann-b", "--algorithm", "ann-fnitsmc"});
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
    CommandResult r = launch::run_command(ProcessSpec{text, argv, env(), {}}, timeout, [obs] {
      if (obs != nullptr) obs->poll();
      return true;
    });
    std::printf("[ client  ] %s -> %s\n%s", text.c_str(), r.status.describe().c_str(), r.output.c_str());
    return r;
  }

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
  std::string log_tail(const std::string& name, std::size_t lines = 30) const {
    std::string text;
    for (const auto& line : launch::tail_lines(log_dir_ / (name + ".log"), lines)) text += "  | " + line + "\n";
    return text;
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
};

/// Live processes running one of `exes` with CDCR_DOMAIN=domain in their environment.
std::vector<std::string> leftover_processes(const std::set<std::string>& exes, std::uint32_t domain) {
  std::vector<std::string> found;
  const std::string marker = "CDCR_DOMAIN=" + std::to_string(domain);
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    const std::string pid = entry.path().filename().string();
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::error_code link_ec;
    const std::string exe = fs::read_symlink(entry.path() / "exe", link_ec).string();
    if (link_ec || !exes.contains(exe)) continue;
    std::ifstream environ_file(entry.path() / "environ", std::ios::binary);
    std::string env((std::istreambuf_iterator<char>(environ_file)), std::istreambuf_iterator<char>());
    bool ours = false;
    for (std::size_t pos = 0; pos < env.size();) {
      const std::size_t end = env.find('\0', pos);
      if (env.compare(pos, (end == std::string::npos ? env.size() : end) - pos, marker) == 0) ours = true;
      if (end == std::string::npos) break;
      pos = end + 1;
    }
    std::ifstream stat(entry.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const auto paren = line.rfind(')');
    const bool zombie = paren != std::string::npos && paren + 2 < line.size() && line[paren + 2] == 'Z';
    if (ours && !zombie) found.push_back(pid + " " + exe);
  }
  return found;
}

// ---- the fixture -----------------------------------------------------------------------------------

class MultiProcess : public ::testing::Test {
 protected:
  /// Skips the test unless every executable in `exes` was built.
  bool have(std::initializer_list<const char*> exes) {
    for (const char* e : exes) {
      if (e == nullptr) return false;
    }
    return true;
  }

  void start_system(std::uint32_t domain, const std::string& clock) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const fs::path logs = fs::path(CDCR_MP_LOG_DIR) / info->name();
    system_ = std::make_unique<System>(domain, clock, logs);
    observer_ = std::make_unique<Observer>(domain);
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
  void run_circle_until(double t_s) {
    ASSERT_TRUE(observer_->wait_for(
        [&] {
          return std::any_of(observer_->tip_flags.begin(), observer_->tip_flags.end(),
                             [](const auto& kv) { return (kv.second & msg::TIP_VALID) != 0; });
        },
        60s))
        << "no valid tip_state\n"
        << system_->report();
    ASSERT_TRUE(system_->client({"run", "circle", "--timeout-s", "20"}, 30s, observer_.get()).status.success())
        << system_->report();
    ASSERT_TRUE(observer_->wait_for(
        [&] {
          system_->track(shm_);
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

  std::unique_ptr<System> system_;
  std::unique_ptr<Observer> observer_;
  dds::test::ShmTracker shm_;
  bool killed_ = false;
};

#define REQUIRE_SERVICES(...)                                                        \
  do {                                                                               \
    if (!have({__VA_ARGS__})) GTEST_SKIP() << "a service executable is not built yet"; \
  } while (false)

// (1) Lockstep: the whole loop tracks the circle; mean error within kOfflineFactor of the offline study.
TEST_F(MultiProcess, LockstepTracksTheCircleLikeTheOfflineStudy) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(40, "lockstep");
  system_->start_default();
  wait_idle();
  run_circle_until(0.0);
  wait_hold();
  observer_->poll();
  const auto range = observer_->track_cycles();
  ASSERT_TRUE(range.has_value());
  const Stats e = stats(observer_->track_errors_cm());
  std::printf("[ figures ] lockstep circle, fnitsmc, estimate feedback: mean %.4f cm, peak %.4f cm over %zu cycles "
              "(%llu..%llu)\n",
              e.mean, e.max, e.n, static_cast<unsigned long long>(range->first),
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
#ifdef CDCR_HAVE_STUDY
  study::ClosedLoopStudy offline(study::load_study_config());
  const auto result = offline.run(study::RunSpec{"fnitsmc", "circle", true, study::Feedback::kEstimate, 1e-3}, false);
  std::printf("[ figures ] offline fnitsmc circle water estimate 1 kHz: mean %.4f cm\n",
              result.metrics.mean_abs_error_cm);
  EXPECT_LE(e.mean, kOfflineFactor * result.metrics.mean_abs_error_cm);
#else
  GTEST_SKIP() << "cdcr::study not built: the numeric comparison with the offline study is left out";
#endif
}

// (2) A mid-run switch: zero cycles without a command, a bounded command jump, no error spike.
TEST_F(MultiProcess, MidRunSwitchIsBumplessWithNoCycleWithoutCommand) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(41, "lockstep");
  system_->start_default();
  wait_idle();
  run_circle_until(0.0);
  const std::uint64_t track_start = observer_->track_cycles().value().first;
  const CommandResult sw =
      system_->client({"switch", "ann-b", "--at-s", "2.5", "--timeout-s", "60", "--switch-wait-s", "600"}, kRunBudget,
                      observer_.get());
  ASSERT_TRUE(sw.status.success()) << system_->report();
  wait_hold();
  observer_->poll();

  // The decision: active ann-b, standby fnitsmc-a, effective at the cycle where the trajectory reaches 2.5 s.
  std::optional<msg::ActiveController> decision;
  for (const auto& ac : observer_->active) {
    if (ac.active_id() == kIdB) decision = ac;
  }
  ASSERT_TRUE(decision.has_value()) << "no active_controller naming ann-b";
  EXPECT_EQ(decision->standby_id(), kIdA);
  const std::uint64_t effective = decision->effective_cycle();
  if (observer_->reference.contains(effective) && observer_->reference.contains(effective - 1)) {
    EXPECT_GE(observer_->reference.at(effective).t_s, 2.5 - 1e-9);
    EXPECT_LT(observer_->reference.at(effective - 1).t_s, 2.5);
  } else {
    std::printf("[ note    ] the test missed the references around the effective cycle\n");
  }

  // The first cycle whose torque comes from ann-b (the bridge may keep fnitsmc-a's a little: late handover).
  std::optional<std::uint64_t> applied;
  for (const auto& [k, cmd] : observer_->torque) {
    if (cmd.source_controller_id() == kIdB) {
      applied = k;
      break;
    }
  }
  ASSERT_TRUE(applied.has_value()) << "the bridge never applied ann-b";
  std::printf("[ figures ] switch: effective cycle %llu, first applied %llu (late by %llu)\n",
              static_cast<unsigned long long>(effective), static_cast<unsigned long long>(*applied),
              static_cast<unsigned long long>(*applied - effective));
  EXPECT_GE(*applied, effective);
  EXPECT_LE(*applied - effective, 5u);

  // Zero cycles without a command, from the track's start to the end of the run.
  const std::uint64_t last = observer_->torque.rbegin()->first;
  const auto check = check_commands(track_start, last);
  EXPECT_TRUE(check.not_from_controller.empty()) << check.not_from_controller.size()
                                                 << " cycles without a controller command, first "
                                                 << check.not_from_controller.front();
  const auto& ms_first = motor_state_at(track_start);
  const auto& ms_last = observer_->motor_state.rbegin()->second;
  EXPECT_EQ(ms_last.cycles_without_command_total(), ms_first.cycles_without_command_total());
  EXPECT_EQ(ms_last.switches_total() - ms_first.switches_total(), 1u);
  EXPECT_EQ(ms_last.fallbacks_total(), ms_first.fallbacks_total());

  // The command jump at the switch against the per-cycle steps before it.
  // (Consecutive cycles the test received only.)
  const auto step_at = [&](std::uint64_t k) -> std::optional<double> {   // |torque(k) - torque(k-1)|, max over motors
    const auto now = observer_->torque.find(k);
    const auto prev = observer_->torque.find(k - 1);
    if (now == observer_->torque.end() || prev == observer_->torque.end()) return std::nullopt;
    double step = 0;
    for (std::size_t c = 0; c < 4; ++c) {
      step = std::max(step, std::abs(now->second.torque_Nm()[c] - prev->second.torque_Nm()[c]));
    }
    return step;
  };
  double step_before = 0;
  for (std::uint64_t k = *applied - kWindow; k < *applied; ++k) step_before = std::max(step_before, step_at(k).value_or(0.0));
  const auto jump_at_switch = step_at(*applied);
  ASSERT_TRUE(jump_at_switch.has_value()) << "the test missed the torque commands around the switch";
  const double jump = *jump_at_switch;
  std::printf("[ figures ] switch torque jump %.5f N m; largest per-cycle step in the %llu cycles before %.5f N m\n",
              jump, static_cast<unsigned long long>(kWindow), step_before);
  EXPECT_LE(jump, kSwitchJumpFactor * step_before + kSwitchJumpFloor_Nm);

  // No tracking-error spike after the switch.
  const auto errors = observer_->track_errors_cm();
  const Stats before = stats(errors, *applied - kWindow, *applied - 1);
  const Stats after = stats(errors, *applied, *applied + kWindow);
  std::printf("[ figures ] error before the switch: mean %.4f peak %.4f cm; after: mean %.4f peak %.4f cm\n",
              before.mean, before.max, after.mean, after.max);
  EXPECT_LE(after.max, kEventPeakBound_cm);
  expect_torques_sane();
}

// (3) kill -9 of the active controller: the bridge falls back to the standby within kFallbackCycles,
// the supervisor records it, the error stays bounded.
TEST_F(MultiProcess, KillOfTheActiveControllerFallsBackToTheStandby) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(42, "lockstep");
  system_->start_default();
  wait_idle();
  run_circle_until(1.0);
  system_->track(shm_);
  const std::uint64_t kill_cycle = observer_->newest_cycle;
  const std::uint64_t fallbacks_before = motor_state_at(kill_cycle).fallbacks_total();
  ASSERT_EQ(observer_->torque.rbegin()->second.source_controller_id(), kIdA);
  killed_ = true;
  ASSERT_TRUE(system_->group().signal(system_->id("fnitsmc-a"), SIGKILL));
  const ExitStatus killed = system_->group().wait(system_->id("fnitsmc-a"), 10s);
  EXPECT_EQ(killed.signal, SIGKILL);

  std::optional<std::uint64_t> fallback_cycle;
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        for (auto it = observer_->torque.upper_bound(kill_cycle); it != observer_->torque.end(); ++it) {
          if (it->second.source_controller_id() == kIdB) {
            fallback_cycle = it->first;
            return true;
          }
        }
        return false;
      },
      60s))
      << "the bridge never applied the standby\n"
      << system_->log_tail("motor_bridge") << system_->report();
  std::printf("[ figures ] fallback: kill at cycle >= %llu, standby applied from cycle %llu (%llu cycles)\n",
              static_cast<unsigned long long>(kill_cycle), static_cast<unsigned long long>(*fallback_cycle),
              static_cast<unsigned long long>(*fallback_cycle - kill_cycle));
  EXPECT_LE(*fallback_cycle - kill_cycle, kFallbackCycles);
  // Meanwhile the bridge held the last tensions: a command every cycle, never the ramp or zero torque.
  for (std::uint64_t k = kill_cycle; k <= *fallback_cycle; ++k) {
    if (!observer_->torque.contains(k)) continue;   // not received by the test
    const auto mode = observer_->torque.at(k).bridge_mode();
    EXPECT_TRUE(mode == msg::BRIDGE_APPLYING || mode == msg::BRIDGE_FAILSAFE_HOLD) << "cycle " << k << " mode " << mode;
  }

  // The supervisor records it and names the standby active.
  EXPECT_TRUE(observer_->wait_for(
      [&] { return observer_->have_status && observer_->status.fallbacks_total() >= 1 &&
                   observer_->status.active_controller_id() == kIdB; },
      10s))
      << "system_status: fallbacks " << observer_->status.fallbacks_total() << ", active "
      << observer_->status.active_controller_id() << "\n"
      << system_->log_tail("supervisor");
  EXPECT_NE(dds::field_view(observer_->status.last_event()).find("fallback"), std::string_view::npos)
      << dds::field_view(observer_->status.last_event());
  observer_->wait_for([&] { return observer_->newest_cycle > *fallback_cycle + kWindow; }, kRunBudget);
  EXPECT_EQ(observer_->motor_state.rbegin()->second.fallbacks_total(), fallbacks_before + 1);

  const auto errors = observer_->track_errors_cm();
  const Stats before = stats(errors, kill_cycle - kWindow, kill_cycle);
  const Stats after = stats(errors, kill_cycle, *fallback_cycle + kWindow);
  std::printf("[ figures ] error before the kill: peak %.4f cm; after, to %llu cycles past the fallback: peak %.4f cm\n",
              before.max, static_cast<unsigned long long>(kWindow), after.max);
  EXPECT_LE(after.max, kEventPeakBound_cm);
  wait_hold();
  expect_torques_sane();
}

// (3b) The estimator restarts mid-run: controllers hold (no valid estimate: last tensions), then resume.
TEST_F(MultiProcess, EstimatorRestartControllersHoldThenResume) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(43, "lockstep");
  system_->start_default();
  wait_idle();
  run_circle_until(1.0);
  system_->track(shm_);
  killed_ = true;
  ASSERT_TRUE(system_->group().signal(system_->id("imu_estimator"), SIGKILL));
  ASSERT_FALSE(system_->group().wait(system_->id("imu_estimator"), 10s).running());
  const std::uint64_t kill_cycle = observer_->newest_cycle;

  // Controllers hold: cycles go on (the plant drops the dead member after its ack timeout, the
  // controllers give up on tip_state after input_timeout_s), marked invalid input. Several such
  // cycles before the restart, so the hold is seen, not only the first give-up.
  constexpr int kHeldCycles = 5;
  int held = 0;
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        const auto& a = observer_->cable_cmd[kIdA];
        held = 0;
        for (auto it = a.upper_bound(kill_cycle); it != a.end(); ++it) {
          held += it->second.update_status == msg::UPDATE_INVALID_INPUT ? 1 : 0;
        }
        return held >= kHeldCycles;
      },
      60s))
      << "the active controller never reported missing inputs after the estimator died\n"
      << system_->log_tail("fnitsmc-a");
  const std::uint64_t outage_cycle = observer_->newest_cycle;
  system_->start("imu_estimator_2", kEstimatorExe);
  system_->track(shm_);

  // ... then resume: a valid estimate from the new estimator, commands computed from it again.
  std::optional<std::uint64_t> resumed;
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        system_->track(shm_);
        const auto& a = observer_->cable_cmd[kIdA];
        for (auto it = a.upper_bound(outage_cycle); it != a.end(); ++it) {
          const auto flags = observer_->tip_flags.find(it->first);
          if ((it->second.update_status == msg::UPDATE_OK || it->second.update_status == msg::UPDATE_TENSION_SATURATED) &&
              flags != observer_->tip_flags.end() && (flags->second & msg::TIP_VALID) != 0) {
            resumed = it->first;
            return true;
          }
        }
        return false;
      },
      120s))
      << "the controllers did not resume after the estimator restart\n"
      << system_->log_tail("imu_estimator_2") << system_->log_tail("fnitsmc-a");
  std::printf("[ figures ] estimator killed at cycle >= %llu, %d cycles held, restarted at %llu, control resumed at %llu\n",
              static_cast<unsigned long long>(kill_cycle), held, static_cast<unsigned long long>(outage_cycle),
              static_cast<unsigned long long>(*resumed));
  // The bridge never lost the active controller (no fallback, no failsafe ramp) through the outage.
  for (std::uint64_t k = kill_cycle; k <= *resumed; ++k) {
    if (!observer_->torque.contains(k)) continue;
    EXPECT_NE(observer_->torque.at(k).bridge_mode(), msg::BRIDGE_FAILSAFE_RAMP) << "cycle " << k;
    EXPECT_NE(observer_->torque.at(k).bridge_mode(), msg::BRIDGE_ESTOP) << "cycle " << k;
  }
  const auto errors = observer_->track_errors_cm();
  const Stats after = stats(errors, *resumed, *resumed + kWindow);
  std::printf("[ figures ] error in the %llu cycles after the resume: mean %.4f peak %.4f cm\n",
              static_cast<unsigned long long>(kWindow), after.mean, after.max);
  wait_hold();
  expect_torques_sane();
}

// (4) Rogue writers: NaN / out-of-range cable commands and out-of-range references are rejected,
// counted in the status, and the robot does not notice.
TEST_F(MultiProcess, RogueWritersAreRejectedCountedAndHarmless) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(44, "lockstep");
  system_->start_default();
  wait_idle();
  run_circle_until(1.0);
  system_->track(shm_);
  const std::uint64_t start_cycle = observer_->newest_cycle;
  const auto& ms0 = motor_state_at(start_cycle);
  const std::uint64_t rejected_before = ms0.commands_rejected_total();
  const std::uint64_t ignored_before = ms0.commands_ignored_total();
  const std::uint64_t fallbacks_before = ms0.fallbacks_total();
  const std::uint64_t inputs_rejected_before = observer_->status.controller_inputs_rejected_total();

  dds::Writer<msg::CableCmd> rogue_cmd(observer_->participant(), dds::topics::kCableCmd);
  dds::Writer<msg::Reference> rogue_ref(observer_->participant(), dds::topics::kReference);
  ASSERT_TRUE(observer_->wait_for([&] { return rogue_cmd.matched_readers() > 0 && rogue_ref.matched_readers() > 0; }, 10s));

  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::array<std::array<double, 4>, 3> bad_tensions{{{nan, 10, 10, 10}, {1e6, 10, 10, 10}, {-5, 10, 10, 10}}};
  int written = 0;
  // Isolated samples (one every 50 cycles): even one that displaces the real command of its cycle
  // costs a single held cycle, never a fallback (that needs 3 in a row).
  for (int burst = 0; burst < 12; ++burst) {
    const std::uint64_t k = observer_->newest_cycle + 1;
    msg::CableCmd cmd;
    // Alternately a stranger and the active controller's own id (impersonation).
    cmd.controller_id(burst % 2 == 0 ? dds::controller_id_of("rogue") : kIdA);
    cmd.update_status(msg::UPDATE_OK);
    cmd.role(msg::ROLE_ACTIVE);
    cmd.header().cycle(k);
    cmd.tension_N(bad_tensions[static_cast<std::size_t>(burst) % 3]);
    rogue_cmd.write_stamped(cmd);

    msg::Reference ref;
    ref.header().cycle(k);
    ref.trajectory_id(kRogueTrajectoryId);
    ref.segment(msg::SEGMENT_TRACK);
    ref.t_s(1.0);
    ref.p_WT_m(burst % 2 == 0 ? std::array<double, 3>{nan, 0, 0.2} : std::array<double, 3>{1.0, 1.0, -3.0});
    rogue_ref.write_stamped(ref);
    ++written;
    ASSERT_TRUE(observer_->wait_for([&] { return observer_->newest_cycle >= k + 50; }, 60s)) << system_->report();
  }
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        return observer_->status.bridge_commands_rejected_total() > rejected_before &&
               observer_->status.controller_inputs_rejected_total() > inputs_rejected_before;
      },
      30s))
      << "system_status: bridge_commands_rejected_total " << observer_->status.bridge_commands_rejected_total()
      << " (before " << rejected_before << "), controller_inputs_rejected_total "
      << observer_->status.controller_inputs_rejected_total() << " (before " << inputs_rejected_before << ")\n"
      << system_->log_tail("motor_bridge") << system_->log_tail("fnitsmc-a");
  const auto& ms1 = observer_->motor_state.rbegin()->second;
  std::printf("[ figures ] %d rogue cable commands and references: bridge rejected %llu, ignored %llu; controllers "
              "rejected %llu inputs\n",
              written, static_cast<unsigned long long>(ms1.commands_rejected_total() - rejected_before),
              static_cast<unsigned long long>(ms1.commands_ignored_total() - ignored_before),
              static_cast<unsigned long long>(observer_->status.controller_inputs_rejected_total() -
                                              inputs_rejected_before));
  // The robot did not notice: same controller applied, no fallback, sane torques, no error spike.
  EXPECT_EQ(ms1.fallbacks_total(), fallbacks_before);
  EXPECT_EQ(ms1.applied_controller_id(), kIdA);
  expect_torques_sane();
  const auto errors = observer_->track_errors_cm();
  const Stats before = stats(errors, start_cycle - kWindow, start_cycle);
  const Stats during = stats(errors, start_cycle, observer_->newest_cycle);
  std::printf("[ figures ] error before the rogues: peak %.4f cm; while they wrote: peak %.4f cm\n", before.max,
              during.max);
  EXPECT_LE(during.max, kEventPeakBound_cm);
  wait_hold();
}

// (5) With no arguments (only the domain from the environment) every service starts, the loop runs in
// wall-clock mode at about 1 kHz, and SIGTERM stops each one with exit code 0 (TearDown checks that,
// no leftover process and no leftover shared memory).
TEST_F(MultiProcess, WallClockDefaultsRunAt1kHzAndStopCleanly) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(45, "wall");
  system_->start_default(/*by_hand=*/true);
  ASSERT_TRUE(observer_->wait_for([&] { return observer_->in_state(msg::SYSTEM_IDLE) && observer_->newest_cycle > 0; },
                                  60s))
      << system_->report();
  system_->track(shm_);
  const std::uint64_t c0 = observer_->newest_cycle;
  const auto t0 = Clock::now();
  observer_->wait_for([] { return false; }, 2000ms);
  const double elapsed_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const double rate_hz = static_cast<double>(observer_->newest_cycle - c0) / elapsed_s;
  std::printf("[ figures ] wall clock: %.0f cycles/s\n", rate_hz);
  EXPECT_GT(rate_hz, 200.0);   // a loaded 2-core machine: loose bounds around 1 kHz
  EXPECT_LT(rate_hz, 2000.0);
  std::size_t valid = 0;
  for (const auto& [k, flags] : observer_->tip_flags) valid += (flags & msg::TIP_VALID) != 0 ? 1 : 0;
  EXPECT_GT(valid, 0u) << "no valid tip_state";
  system_->track(shm_);
}

// system.yaml (no script): the whole system runs until SIGINT; then every process is gone, exit 0.
TEST_F(MultiProcess, SystemLaunchFileRunsUntilSigint) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe, kRecorderExe, kLaunchExe);
  constexpr std::uint32_t kDomain = 47;
  const fs::path logs = fs::path(CDCR_MP_LOG_DIR) / "SystemLaunchFileRunsUntilSigint";
  std::error_code ec;
  fs::remove_all(logs, ec);
  fs::create_directories(logs);
  const std::set<std::string> exes{kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe, kRecorderExe};
  ProcessGroup group;
  const auto launcher = group.start(ProcessSpec{
      "cdcr-launch",
      {kLaunchExe, (fs::path(CDCR_SOURCE_DIR) / "deploy/launch/system.yaml").string(), "--domain",
       std::to_string(kDomain), "--qos", CDCR_QOS_FILE, "--log-dir", (logs / "processes").string()},
      {},
      logs / "launcher.log"});
  {
    Observer observer(kDomain);
    EXPECT_TRUE(observer.wait_for([&] { return observer.in_state(msg::SYSTEM_IDLE) && observer.newest_cycle > 100; }, 60s))
        << launch::tail_lines(logs / "launcher.log", 1).size();
    EXPECT_EQ(observer.status.active_controller_id(), kIdA);
    EXPECT_EQ(observer.status.standby_controller_id(), kIdB);
  }
  ASSERT_EQ(::kill(group.pid(launcher), SIGINT), 0);
  const ExitStatus s = group.wait(launcher, 30s);
  std::string log;
  for (const auto& line : launch::tail_lines(logs / "launcher.log", 40)) log += "  | " + line + "\n";
  EXPECT_TRUE(s.success()) << s.describe() << "\n" << log;
  const auto procs = leftover_processes(exes, kDomain);
  EXPECT_TRUE(procs.empty()) << "leftover process: " << procs.front();
  EXPECT_EQ(log.find("stopped with"), std::string::npos) << "a service did not stop cleanly:\n" << log;
  EXPECT_EQ(log.find("did not stop on SIGTERM"), std::string::npos) << log;
}

// The README's main job through the launcher: sim_demo.yaml runs to the end and prints the table.
TEST_F(MultiProcess, SimDemoLaunchFileRunsToTheTable) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe, kRecorderExe, kSimExe,
                   kLaunchExe);
  const fs::path logs = fs::path(CDCR_MP_LOG_DIR) / "SimDemoLaunchFileRunsToTheTable";
  std::error_code ec;
  fs::remove_all(logs, ec);
  const std::set<std::string> exes{kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe, kRecorderExe};
  const CommandResult r = launch::run_command(
      ProcessSpec{"cdcr-launch",
                  {kLaunchExe, (fs::path(CDCR_SOURCE_DIR) / "deploy/launch/sim_demo.yaml").string(), "--domain", "46",
                   "--qos", CDCR_QOS_FILE, "--log-dir", logs.string()},
                  {},
                  {}},
      kRunBudget + 300s);
  std::printf("%s", r.output.c_str());
  EXPECT_TRUE(r.status.success()) << r.status.describe();
  EXPECT_NE(r.output.find("script done"), std::string::npos);
  EXPECT_TRUE(leftover_processes(exes, 46).empty());
}

}  // namespace
}  // namespace cdcr::multiprocess
