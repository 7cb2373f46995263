// Two hosts (issue 4, "Two hosts"): the rig computer's side and the workstation's side, each started
// with its own launch file by cdcr-launch in its own Linux network namespace, the two joined by a
// veth pair with addresses from a private /30, over the host profiles of deploy/hosts/ generated
// for those addresses. Nothing crosses but UDP between the two addresses: no shared memory (the
// profiles are UDP only), and loopback is per namespace. The checks read what the run left behind
// (the workstation's recording, the rig's bridge log), as an operator would after a real run.
//
// (1) TwoHosts.DiscoveryServerLockstepTracksTheCircleAndSwitches: rig_sim_demo.yaml +
//     workstation_sim_demo.yaml (the demo split in two, lockstep with lockstep_deterministic.yaml:
//     deterministic figures, wall clock would only add the shared machine's noise), discovery through
//     fast-discovery-server on the rig. The track's mean error is within kOfflineFactor of the
//     offline study (the larger of the two controllers' offline means: the track is FNITSMC before the
//     switch and ANN-FNITSMC after it); the switch at 2.5 s goes from fnitsmc-a to ann-b once, at or
//     within kSwitchLateCycles of its effective cycle, with no cycle without a command at the bridge.
// (2) TwoHosts.InitialPeersControllersKilledLeaveTheRigInFailsafe: rig.yaml (the production file,
//     its default timeouts) + tests/multihost/workstation_failsafe.yaml, discovery by initial peers,
//     in lockstep (--clock lockstep on both launchers). Both controllers on the workstation are
//     SIGKILLed while tracking: the rig's bridge holds the last tensions for failsafe.hold_s, then
//     ramps (recording and bridge log), the supervisor goes to fault, and no torque command after
//     the kill comes from a controller. Not wall clock: on this shared 2-core machine (load average
//     ~10 while other builds ran) the 1 kHz loop across the two namespaces missed so many cycles that
//     the bridge was in its failsafe (even ramping) before the kill, which would prove nothing.
// (3) TwoHosts.SecureInitialPeersDemoTracksTheCircleAndSwitches: (1) with DDS Security on both hosts
//     (make_pki.sh, every process its own identity), initial peers, one process started a second.
// TwoHostProfiles.*: the committed deploy/hosts/lab/ files are the generator's output, and both
// files parse in Fast DDS with the profiles the launch files name (no root needed).
// TwoHostUnits.*: systemd-analyze verify on both units, install.sh --dry-run (no root needed).
//
// Root (CAP_NET_ADMIN) is needed for the namespaces: without it the two-host tests are skipped with
// the reason, never passed.

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLParser.h>
#include <fastrtps/xmlparser/XMLTree.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "motor_bridge/bridge_config.hpp"
#include "services/record_batch.hpp"
#include "recorder/recording.hpp"
#include "tests/support/harness.hpp"
#include "tools/launch/process_group.hpp"

namespace cdcr::multihost {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using launch::ExitStatus;
using launch::ProcessGroup;
using launch::ProcessSpec;
using test_harness::describe;
using test_harness::file_text;
using test_harness::kIdA;
using test_harness::run_tool;
using test_harness::kIdB;
using Clock = std::chrono::steady_clock;

// Mean tracking error within this factor of the offline study's (as tests/multiprocess).
constexpr double kOfflineFactor = 1.5;
// First cycle with ann-b's torque minus the effective cycle (tests/multiprocess: measured 0).
constexpr std::uint64_t kSwitchLateCycles = 2;
// Wall-time budgets: a lockstep circle takes 10-40 s on this machine, the whole demo with cdcr-sim
// about a minute; fail in bounded time.
constexpr auto kDemoBudget = 420s;
constexpr auto kFailsafeBudget = 180s;
// Starts of the secure demo before it counts as failed (each ~1 in 6 on this machine: docs/security.md).
constexpr int kSecureAttempts = 3;
// The hold lasts failsafe.hold_s of plant time (1 cycle = 1 ms): give or take the cycle the bridge
// notices the missing command and the plant's overrun handling in wall mode (the timer restarts).
constexpr double kHoldToleranceFactor = 0.2;

/// Two network namespaces joined by a veth pair, removed (with the pair) on destruction, also when
/// the test fails. Names carry the test's tag (its domain) so that a crashed earlier run's leftovers
/// are removed first instead of colliding.
class NetnsPair {
 public:
  explicit NetnsPair(std::uint32_t tag)
      : rig_("cdcr-mh" + std::to_string(tag) + "-rig"),
        ws_("cdcr-mh" + std::to_string(tag) + "-ws"),
        rig_if_("cmh" + std::to_string(tag) + "r"),
        ws_if_("cmh" + std::to_string(tag) + "w"),
        // A private /30: .1 the rig computer, .2 the workstation.
        rig_ip_("10.250." + std::to_string(tag) + ".1"),
        ws_ip_("10.250." + std::to_string(tag) + ".2") {}
  ~NetnsPair() { remove(); }
  NetnsPair(const NetnsPair&) = delete;
  NetnsPair& operator=(const NetnsPair&) = delete;

  /// Creates both namespaces and the link. On failure returns why (the failing command and its
  /// output) and leaves nothing behind.
  std::optional<std::string> create() {
    remove();   // a crashed earlier run's
    const std::vector<std::vector<std::string>> steps{
        {"ip", "netns", "add", rig_},
        {"ip", "netns", "add", ws_},
        {"ip", "link", "add", rig_if_, "type", "veth", "peer", "name", ws_if_},
        {"ip", "link", "set", rig_if_, "netns", rig_},
        {"ip", "link", "set", ws_if_, "netns", ws_},
        {"ip", "-n", rig_, "addr", "add", rig_ip_ + "/30", "dev", rig_if_},
        {"ip", "-n", ws_, "addr", "add", ws_ip_ + "/30", "dev", ws_if_},
        {"ip", "-n", rig_, "link", "set", rig_if_, "up"},
        {"ip", "-n", ws_, "link", "set", ws_if_, "up"},
        // A host's processes reach each other through its own address: delivered over loopback.
        {"ip", "-n", rig_, "link", "set", "lo", "up"},
        {"ip", "-n", ws_, "link", "set", "lo", "up"},
    };
    for (const auto& step : steps) {
      const auto r = run_tool(step);
      if (!r.status.success()) {
        remove();
        std::string why = describe(step);   // (built by append: GCC 12 warns falsely on "'" + string)
        why.append(" failed (").append(r.status.describe()).append("): ").append(r.output);
        return why;
      }
    }
    return std::nullopt;
  }

  void remove() {
    // Deleting a namespace deletes the veth end inside it, and with it the pair.
    for (const auto& ns : {rig_, ws_}) {
      if (fs::exists("/run/netns/" + ns)) run_tool({"ip", "netns", "del", ns});
    }
    if (run_tool({"ip", "link", "show", rig_if_}).status.success()) run_tool({"ip", "link", "del", rig_if_});
  }

  /// Bytes the rig's end of the link sent and received so far (ip -s link), if readable.
  std::optional<std::pair<std::uint64_t, std::uint64_t>> rig_link_bytes() const {
    const auto r = run_tool({"ip", "-n", rig_, "-j", "-s", "link", "show", "dev", rig_if_});
    if (!r.status.success()) return std::nullopt;
    try {
      const auto j = nlohmann::json::parse(r.output).at(0).at("stats64");
      return std::make_pair(j.at("tx").at("bytes").get<std::uint64_t>(), j.at("rx").at("bytes").get<std::uint64_t>());
    } catch (const std::exception&) {
      return std::nullopt;
    }
  }

  const std::string& rig() const { return rig_; }
  const std::string& ws() const { return ws_; }
  const std::string& rig_ip() const { return rig_ip_; }
  const std::string& ws_ip() const { return ws_ip_; }

 private:
  std::string rig_, ws_, rig_if_, ws_if_, rig_ip_, ws_ip_;
};

// ---- the recording, by cycle ----------------------------------------------------------------------

struct Ref {
  std::array<double, 3> p_WT_m{};
  std::uint32_t segment = 0;
  std::uint32_t trajectory_id = 0;
};
struct Torque {
  std::uint32_t source_controller_id = 0;
  std::uint32_t bridge_mode = 0;
};
struct BridgeCounts {
  std::uint64_t cycles_without_command_total = 0;
  std::uint64_t switches_total = 0;
  std::uint64_t fallbacks_total = 0;
};
struct Decision {
  std::uint32_t active_id = 0;
  std::uint32_t standby_id = 0;
  std::uint64_t effective_cycle = 0;
};

/// What the checks need from a recording (recorder/recording.hpp), indexed by cycle.
struct RunRecord {
  std::map<std::uint64_t, std::array<double, 3>> truth;
  std::map<std::uint64_t, Ref> reference;
  std::map<std::uint64_t, Torque> torque;
  std::map<std::uint64_t, BridgeCounts> bridge;
  std::vector<Decision> decisions;
  std::map<std::uint32_t, std::uint64_t> last_cmd_cycle;   // per controller id: recorded or applied
  std::vector<std::pair<std::uint64_t, std::uint32_t>> states;   // (cycle, SYSTEM_*)

  static RunRecord read(const fs::path& file) {
    const recording::Recording rec = recording::read_recording(file);
    RunRecord run;
    const auto table = [&](std::string_view topic) -> const recording::Table& {
      const recording::Table* t = rec.find(topic);
      if (t == nullptr) throw std::runtime_error(file.string() + ": no " + std::string(topic) + " samples");
      return *t;
    };
    const auto cycle_of = [](const recording::Table& t, std::size_t row) {
      return t.unsigned_integer(row, t.column("header.cycle"));
    };
    {
      const auto& t = table("sim/ground_truth");
      for (std::size_t r = 0; r < t.rows(); ++r)
        run.truth[cycle_of(t, r)] = {t.number(r, t.column("p_WT_m_0")), t.number(r, t.column("p_WT_m_1")),
                                     t.number(r, t.column("p_WT_m_2"))};
    }
    {
      const auto& t = table("cdcr/reference");
      for (std::size_t r = 0; r < t.rows(); ++r)
        run.reference[cycle_of(t, r)] =
            Ref{{t.number(r, t.column("p_WT_m_0")), t.number(r, t.column("p_WT_m_1")), t.number(r, t.column("p_WT_m_2"))},
                static_cast<std::uint32_t>(t.unsigned_integer(r, t.column("segment"))),
                static_cast<std::uint32_t>(t.unsigned_integer(r, t.column("trajectory_id")))};
    }
    {
      const auto& t = table("rig/motor_torque_cmd");
      for (std::size_t r = 0; r < t.rows(); ++r)
        run.torque[cycle_of(t, r)] =
            Torque{static_cast<std::uint32_t>(t.unsigned_integer(r, t.column("source_controller_id"))),
                   static_cast<std::uint32_t>(t.unsigned_integer(r, t.column("bridge_mode")))};
    }
    {
      const auto& t = table("cdcr/motor_state");
      for (std::size_t r = 0; r < t.rows(); ++r)
        run.bridge[cycle_of(t, r)] = BridgeCounts{t.unsigned_integer(r, t.column("cycles_without_command_total")),
                                                  t.unsigned_integer(r, t.column("switches_total")),
                                                  t.unsigned_integer(r, t.column("fallbacks_total"))};
      // A killed controller's last commands die with it in its unsent record batch; the bridge's record of
      // the last one it applied says when they ended.
      for (std::size_t r = 0; r < t.rows(); ++r) {
        const auto id = static_cast<std::uint32_t>(t.unsigned_integer(r, t.column("applied_controller_id")));
        if (id != 0) run.last_cmd_cycle[id] = std::max(run.last_cmd_cycle[id], t.unsigned_integer(r, t.column("applied_cycle")));
      }
    }
    if (const auto* t = rec.find("cdcr/active_controller")) {
      for (std::size_t r = 0; r < t->rows(); ++r)
        run.decisions.push_back(Decision{static_cast<std::uint32_t>(t->unsigned_integer(r, t->column("active_id"))),
                                         static_cast<std::uint32_t>(t->unsigned_integer(r, t->column("standby_id"))),
                                         t->unsigned_integer(r, t->column("effective_cycle"))});
    }
    if (const auto* t = rec.find("cdcr/cable_cmd")) {
      for (std::size_t r = 0; r < t->rows(); ++r) {
        const auto id = static_cast<std::uint32_t>(t->unsigned_integer(r, t->column("controller_id")));
        run.last_cmd_cycle[id] = std::max(run.last_cmd_cycle[id], cycle_of(*t, r));
      }
    }
    if (const auto* t = rec.find("cdcr/system_status")) {
      for (std::size_t r = 0; r < t->rows(); ++r)
        run.states.emplace_back(t->unsigned_integer(r, t->column("cycle")),
                                static_cast<std::uint32_t>(t->unsigned_integer(r, t->column("state"))));
    }
    return run;
  }

  /// First and last cycle of the track segment (trajectory_id != 0: a real run).
  std::optional<std::pair<std::uint64_t, std::uint64_t>> track() const {
    std::optional<std::pair<std::uint64_t, std::uint64_t>> range;
    for (const auto& [k, ref] : reference) {
      if (ref.segment != msg::SEGMENT_TRACK || ref.trajectory_id == 0) continue;
      if (!range) range = std::make_pair(k, k);
      range->second = k;
    }
    return range;
  }
  /// |reference - truth| in cm on every track cycle that has both.
  std::map<std::uint64_t, double> track_errors_cm() const {
    std::map<std::uint64_t, double> errors;
    for (const auto& [k, ref] : reference) {
      if (ref.segment != msg::SEGMENT_TRACK || ref.trajectory_id == 0) continue;
      if (const auto gt = truth.find(k); gt != truth.end()) errors[k] = 100.0 * test_harness::norm3(ref.p_WT_m, gt->second);
    }
    return errors;
  }
  /// The bridge's counters as of the newest motor_state at or before cycle k.
  const BridgeCounts& bridge_at(std::uint64_t k) const {
    auto it = bridge.upper_bound(k);
    if (it == bridge.begin()) throw std::runtime_error("no motor_state up to cycle " + std::to_string(k));
    return std::prev(it)->second;
  }
};

std::string tail(const fs::path& file, std::size_t lines = 25) {
  std::string text;
  for (const auto& line : launch::tail_lines(file, lines)) text += "  | " + line + "\n";
  return text;
}

// ---- the fixture ---------------------------------------------------------------------------------

class TwoHosts : public ::testing::Test {
 protected:
  /// Namespaces, host profiles for their addresses, log folder. Skips (with the reason) when the
  /// namespaces cannot be made or an executable is missing.
  void set_up(std::uint32_t domain) {
    domain_ = domain;
    if (test_harness::kLaunchExe == nullptr || test_harness::kPlantExe == nullptr ||
        test_harness::kBridgeExe == nullptr || test_harness::kEstimatorExe == nullptr ||
        test_harness::kControllerExe == nullptr || test_harness::kSupervisorExe == nullptr ||
        test_harness::kRecorderExe == nullptr) {
      GTEST_SKIP() << "a service executable or cdcr-launch is not built";
    }
    if (::geteuid() != 0) GTEST_SKIP() << "not root: network namespaces need CAP_NET_ADMIN (CI runs this as root)";
    if (!launch::resolve_executable("ip", {})) GTEST_SKIP() << "no 'ip' in PATH (Debian package iproute2)";
    if (!launch::resolve_executable("fast-discovery-server", {}))
      GTEST_SKIP() << "no fast-discovery-server in PATH (Debian package fastdds-tools, tools/setup.sh)";
    net_ = std::make_unique<NetnsPair>(domain);
    if (const auto error = net_->create()) {
      net_.reset();
      GTEST_SKIP() << "cannot create the network namespaces: " << *error;
    }
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    logs_ = fs::path(CDCR_MH_LOG_DIR) / info->name();
    std::error_code ec;
    fs::remove_all(logs_, ec);
    fs::create_directories(logs_);
    std::printf("[ logs    ] %s\n[ network ] rig %s (%s), workstation %s (%s)\n", logs_.c_str(), net_->rig().c_str(),
                net_->rig_ip().c_str(), net_->ws().c_str(), net_->ws_ip().c_str());
    const auto gen = run_tool({"bash", (fs::path(CDCR_SOURCE_DIR) / "deploy/hosts/make_host_profiles.sh").string(),
                               "--rig-ip", net_->rig_ip(), "--workstation-ip", net_->ws_ip(), "--out",
                               (logs_ / "hosts").string()});
    ASSERT_TRUE(gen.status.success()) << gen.output;
  }

  void TearDown() override {
    if (group_) group_->stop_all();   // launchers stop their children on SIGTERM
    if (net_ && domain_ != 0) {
      const std::set<std::string> exes{test_harness::kPlantExe,      test_harness::kBridgeExe,
                                       test_harness::kEstimatorExe,  test_harness::kControllerExe,
                                       test_harness::kSupervisorExe, test_harness::kRecorderExe};
      const auto procs = test_harness::leftover_processes(exes, domain_);
      EXPECT_TRUE(procs.empty()) << "leftover process: " << procs.front();
    }
    net_.reset();   // the namespaces go, whatever happened
  }

  /// cdcr-launch FILE in namespace `ns` with the host profile `host` (rig or workstation), the
  /// test's domain and `extra` flags; per-process logs in logs_/<side>/.
  ProcessGroup::Id start_side(const std::string& side, const std::string& ns, const std::string& launch_file,
                              const std::vector<std::string>& extra = {}) {
    if (!group_) group_ = std::make_unique<ProcessGroup>(20000ms);   // > the launchers' own stop grace
    std::vector<std::string> argv{launch::resolve_executable("ip", {})->string(), "netns", "exec", ns,
                                  test_harness::kLaunchExe, launch_file, "--domain", std::to_string(domain_),
                                  "--qos", CDCR_QOS_FILE, "--log-dir", (logs_ / side).string()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    const std::map<std::string, std::string> env{
        {"CDCR_QOS_HOST_FILE", (logs_ / "hosts" / (side + ".xml")).string()},
        // leftover_processes finds our children by it (the launcher also sets it, from --domain).
        {"CDCR_DOMAIN", std::to_string(domain_)}};
    std::printf("[ start   ] %s: %s\n", side.c_str(), describe(argv).c_str());
    return group_->start(ProcessSpec{side, argv, env, logs_ / (side + "-launcher.log")});
  }

  /// Polls until `done` or `budget` passed; fails at once if the launcher `watch` ended meanwhile.
  bool wait_until(const std::function<bool()>& done, std::chrono::milliseconds budget,
                  std::optional<ProcessGroup::Id> watch, const std::string& watch_name) {
    const auto deadline = Clock::now() + budget;
    while (Clock::now() < deadline) {
      if (done()) return true;
      if (watch && !group_->running(*watch)) {
        ADD_FAILURE() << watch_name << " launcher ended early: " << group_->poll(*watch).describe() << "\n"
                      << tail(logs_ / (watch_name + "-launcher.log"));
        return false;
      }
      std::this_thread::sleep_for(100ms);
    }
    return done();
  }

  /// SIGINT to a launcher (what Ctrl-C or systemctl stop does), then its exit within the budget.
  ExitStatus interrupt(ProcessGroup::Id id) {
    group_->signal(id, SIGINT);
    return group_->wait(id, 30s);
  }

  /// rig_sim_demo.yaml and workstation_sim_demo.yaml on the two hosts with `extra` launcher flags, until
  /// the workstation's demo ends (at most `attempts` starts: a failed one is printed, both sides
  /// stopped and started again), then the checks: the rig stops cleanly, every cycle crossed the link,
  /// the switch fnitsmc-a -> ann-b at its effective cycle with no cycle without a command, the mean
  /// error within kOfflineFactor of the offline study.
  void run_demo_and_check(const std::vector<std::string>& extra, int attempts) {
    const test_harness::SourceDirCwd cwd;   // the demo files' config paths are relative to the source tree
    const fs::path src(CDCR_SOURCE_DIR);
    ProcessGroup::Id rig{}, ws{};
    ExitStatus ws_status;
    const auto t0 = Clock::now();
    for (int attempt = 1;; ++attempt) {
      rig = start_side("rig", net_->rig(), (src / "deploy/launch/rig_sim_demo.yaml").string(), extra);
      ws = start_side("workstation", net_->ws(), (src / "deploy/launch/workstation_sim_demo.yaml").string(), extra);
      ASSERT_TRUE(wait_until([&] { return !group_->running(ws); }, kDemoBudget, rig, "rig"))
          << "the workstation's demo did not end within " << kDemoBudget.count() << " s\n"
          << tail(logs_ / "workstation-launcher.log");
      ws_status = group_->poll(ws);
      if (ws_status.success() || attempt >= attempts) break;
      std::printf("[ attempt ] start %d of %d failed (%s): stopping both sides and starting again\n%s", attempt,
                  attempts, ws_status.describe().c_str(), tail(logs_ / "workstation-launcher.log", 8).c_str());
      interrupt(rig);
      // The failed attempt's logs stay for the post-mortem, under attempt-N/.
      const fs::path kept = logs_ / ("attempt-" + std::to_string(attempt));
      std::error_code ec;
      fs::create_directories(kept, ec);
      for (const std::string side : {"rig", "workstation"}) {
        fs::rename(logs_ / side, kept / side, ec);
        fs::rename(logs_ / (side + "-launcher.log"), kept / (side + "-launcher.log"), ec);
      }
      std::printf("[ attempt ] its logs: %s\n", kept.c_str());
    }
    const double demo_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const std::string ws_log = file_text(logs_ / "workstation-launcher.log");
    EXPECT_TRUE(ws_status.success()) << ws_status.describe() << "\n" << tail(logs_ / "workstation-launcher.log", 40)
                                     << "rig:\n" << tail(logs_ / "rig-launcher.log");
    EXPECT_NE(ws_log.find("script done"), std::string::npos) << tail(logs_ / "workstation-launcher.log", 40);
    // The rig side runs until stopped; it stops cleanly on SIGINT.
    ASSERT_TRUE(group_->running(rig)) << tail(logs_ / "rig-launcher.log");
    const ExitStatus rig_status = interrupt(rig);
    EXPECT_TRUE(rig_status.success()) << rig_status.describe() << "\n" << tail(logs_ / "rig-launcher.log");
    const std::string rig_log = file_text(logs_ / "rig-launcher.log");
    EXPECT_EQ(rig_log.find("stopped with"), std::string::npos) << tail(logs_ / "rig-launcher.log", 40);
    std::printf("[ figures ] two-host lockstep demo: %.1f s of wall time\n", demo_s);
    const auto link_bytes = net_->rig_link_bytes();

    const RunRecord run = RunRecord::read(logs_ / "workstation" / "recording.mcap");
    const auto range = run.track();
    ASSERT_TRUE(range.has_value()) << "no track segment in the recording";
    const auto errors = run.track_errors_cm();
    const test_harness::Stats e = test_harness::stats(errors);
    const std::uint64_t track_cycles = range->second - range->first + 1;
    std::printf("[ figures ] track cycles %llu..%llu: mean %.4f cm, peak %.4f cm over %zu cycles\n",
                static_cast<unsigned long long>(range->first), static_cast<unsigned long long>(range->second), e.mean,
                e.max, e.n);
    // The recorder is not a lockstep member: it may miss a sample now and then, not the run.
    EXPECT_GE(static_cast<double>(e.n), 0.95 * static_cast<double>(track_cycles));

    // Every cycle crossed the link both ways (the only path between the namespaces): at least one
    // datagram each way per plant cycle (rig -> workstation: motor_state to the controllers,
    // supervisor and recorder; workstation -> rig: cable_cmd, step acks), each at least the Ethernet,
    // IP, UDP and RTPS headers.
    ASSERT_TRUE(link_bytes.has_value()) << "cannot read the veth's counters";
    constexpr std::uint64_t kMinDatagram_B = 14 + 20 + 8 + 20;
    const std::uint64_t cycles = run.torque.rbegin()->first;
    std::printf("[ figures ] rig's end of the link: %llu bytes sent, %llu received over %llu cycles (%.0f / %.0f per cycle)\n",
                static_cast<unsigned long long>(link_bytes->first), static_cast<unsigned long long>(link_bytes->second),
                static_cast<unsigned long long>(cycles), static_cast<double>(link_bytes->first) / static_cast<double>(cycles),
                static_cast<double>(link_bytes->second) / static_cast<double>(cycles));
    EXPECT_GE(link_bytes->first, cycles * kMinDatagram_B);
    EXPECT_GE(link_bytes->second, cycles * kMinDatagram_B);

    // The switch: one change of the applied controller, fnitsmc-a -> ann-b, at its effective cycle.
    std::optional<Decision> decision;
    for (const auto& d : run.decisions) {
      if (d.active_id == kIdB) decision = d;
    }
    ASSERT_TRUE(decision.has_value()) << "no active_controller naming ann-b in the recording";
    EXPECT_EQ(decision->standby_id, kIdA);
    std::optional<std::uint64_t> first_b;
    std::size_t changes = 0, not_from_controller = 0, recorded = 0;
    std::uint32_t previous = 0;
    for (auto it = run.torque.lower_bound(range->first); it != run.torque.end() && it->first <= range->second; ++it) {
      ++recorded;
      const Torque& t = it->second;
      if (t.bridge_mode != msg::BRIDGE_APPLYING || (t.source_controller_id != kIdA && t.source_controller_id != kIdB))
        ++not_from_controller;
      if (previous != 0 && t.source_controller_id != previous) ++changes;
      if (t.source_controller_id == kIdB && !first_b) first_b = it->first;
      previous = t.source_controller_id;
    }
    ASSERT_TRUE(first_b.has_value()) << "the bridge never applied ann-b";
    std::printf("[ figures ] switch: effective cycle %llu, first ann-b torque %llu; %zu torque commands recorded on "
                "the track, %zu not from a controller\n",
                static_cast<unsigned long long>(decision->effective_cycle), static_cast<unsigned long long>(*first_b),
                recorded, not_from_controller);
    EXPECT_GE(*first_b, decision->effective_cycle);
    EXPECT_LE(*first_b - decision->effective_cycle, kSwitchLateCycles);
    EXPECT_EQ(changes, 1u);
    EXPECT_EQ(not_from_controller, 0u);
    // The bridge's own counters (authoritative: the recorder is not a lockstep member).
    const BridgeCounts& at_start = run.bridge_at(range->first);
    const BridgeCounts& at_end = run.bridge_at(range->second);
    EXPECT_EQ(at_end.cycles_without_command_total, at_start.cycles_without_command_total);
    EXPECT_EQ(at_end.switches_total - at_start.switches_total, 1u);
    EXPECT_EQ(at_end.fallbacks_total, at_start.fallbacks_total);

    // Tracking like the offline study (the larger of the two controllers' offline means: the track is
    // FNITSMC's before the switch and ANN-FNITSMC's after it).
    const auto offline_a = test_harness::offline_reference("fnitsmc", "circle");
    const auto offline_b = test_harness::offline_reference("ann-fnitsmc", "circle");
    if (!offline_a || !offline_b) GTEST_SKIP() << "cdcr::study not built: the comparison with the offline study is left out";
    const double reference_cm = std::max(offline_a->mean_cm, offline_b->mean_cm);
    std::printf("[ figures ] offline circle (water, estimate, 1 kHz): fnitsmc mean %.4f cm, ann-fnitsmc mean %.4f cm; "
                "two-host/offline %.3f (bound %.2f)\n",
                offline_a->mean_cm, offline_b->mean_cm, e.mean / reference_cm, kOfflineFactor);
    EXPECT_LE(e.mean, kOfflineFactor * reference_cm);
  }

  std::uint32_t domain_ = 0;
  std::unique_ptr<NetnsPair> net_;
  std::unique_ptr<ProcessGroup> group_;
  fs::path logs_;
};

TEST_F(TwoHosts, DiscoveryServerLockstepTracksTheCircleAndSwitches) {
  set_up(60);
  if (IsSkipped() || HasFatalFailure()) return;
  run_demo_and_check({}, 1);
}

// (3) The same demo with DDS Security on both hosts (deploy/security/make_pki.sh, every process with its
// identity, the launchers' --security), discovery by initial peers (fast-discovery-server is not a
// secure participant: docs/security.md), one process a second (--start-gap-s 1: Fast DDS 2.9.1's
// secure matching of simultaneous starts, docs/security.md). A start whose pair never matched is
// retried (printed), at most kSecureAttempts times.
TEST_F(TwoHosts, SecureInitialPeersDemoTracksTheCircleAndSwitches) {
  set_up(62);
  if (IsSkipped() || HasFatalFailure()) return;
  const fs::path pki = logs_ / "pki";
  const auto made = run_tool({"bash", (fs::path(CDCR_SOURCE_DIR) / "deploy/security/make_pki.sh").string(), "--out",
                              pki.string(), "--force"},
                             120s);
  ASSERT_TRUE(made.status.success()) << made.output;
  run_demo_and_check({"--qos-profile", "cdcr_net_peers", "--security", pki.string(), "--start-gap-s", "1"},
                     kSecureAttempts);
}

TEST_F(TwoHosts, InitialPeersControllersKilledLeaveTheRigInFailsafe) {
  set_up(61);
  if (IsSkipped() || HasFatalFailure()) return;
  const test_harness::SourceDirCwd cwd;
  const fs::path src(CDCR_SOURCE_DIR);
  const std::vector<std::string> peers{"--qos-profile", "cdcr_net_peers", "--clock", "lockstep"};
  const auto rig = start_side("rig", net_->rig(), (src / "deploy/launch/rig.yaml").string(), peers);
  const auto ws = start_side("workstation", net_->ws(), (src / "tests/multihost/workstation_failsafe.yaml").string(), peers);

  // The workstation's script kills both controllers while tracking, waits for the supervisor's fault,
  // then holds the recorder open; the rig's bridge log, from the kill on, says when it ramps.
  const fs::path bridge_log = logs_ / "rig" / "motor_bridge.log";
  const fs::path ws_launcher_log = logs_ / "workstation-launcher.log";
  ASSERT_TRUE(wait_until([&] { return file_text(ws_launcher_log).find("sent SIGKILL to ann-b") != std::string::npos; },
                         kFailsafeBudget, ws, "workstation"))
      << "the workstation's script did not kill the controllers\n" << tail(ws_launcher_log, 40);
  const std::size_t kill_offset = file_text(bridge_log).size();
  const auto ramped = [&] {
    const std::string text = file_text(bridge_log);
    if (text.size() <= kill_offset) return false;
    const std::string after = text.substr(kill_offset);
    return after.find("-> ramp") != std::string::npos || after.find(" mode ramp ") != std::string::npos ||
           after.find("-> pretension") != std::string::npos;
  };
  ASSERT_TRUE(wait_until(ramped, kFailsafeBudget, rig, "rig"))
      << "the rig's bridge did not ramp within " << kFailsafeBudget.count() << " s\n"
      << tail(bridge_log) << "workstation:\n" << tail(logs_ / "workstation-launcher.log", 40);
  // The script's `wait --state fault` succeeded: it went on to its last, open-ended step (the sleep of
  // workstation_failsafe.yaml).
  ASSERT_TRUE(wait_until([&] { return file_text(ws_launcher_log).find(": sleep 120 s") != std::string::npos; },
                         kFailsafeBudget, ws, "workstation"))
      << "the supervisor did not go to fault\n" << tail(ws_launcher_log, 40);
  // The bridge logs its mode change before the cycle's motor_state goes into its record batch, and the
  // batch leaves up to a batch period later: give it time to reach the workstation's recorder.
  std::this_thread::sleep_for(20 * dds::RecordBatcher::kPeriod);
  const ExitStatus ws_status = interrupt(ws);
  EXPECT_TRUE(ws_status.success()) << ws_status.describe() << "\n" << tail(logs_ / "workstation-launcher.log", 40);
  // The rig side is still running, in its failsafe, with no workstation at all now.
  EXPECT_TRUE(group_->running(rig)) << tail(logs_ / "rig-launcher.log");
  const ExitStatus rig_status = interrupt(rig);
  EXPECT_TRUE(rig_status.success()) << rig_status.describe() << "\n" << tail(logs_ / "rig-launcher.log");

  const RunRecord run = RunRecord::read(logs_ / "workstation" / "recording.mcap");
  const auto range = run.track();
  ASSERT_TRUE(range.has_value()) << "no track segment in the recording: the loop never ran across the link";
  // Before the kill the loop ran across the link: the bridge applied fnitsmc-a's commands on the track.
  std::size_t applied_a = 0;
  for (auto it = run.torque.lower_bound(range->first); it != run.torque.end(); ++it)
    if (it->second.bridge_mode == msg::BRIDGE_APPLYING && it->second.source_controller_id == kIdA) ++applied_a;
  EXPECT_GT(applied_a, 0u) << "no torque from fnitsmc-a on the track";
  std::uint64_t last_cmd = 0;
  for (const auto& [id, k] : run.last_cmd_cycle) last_cmd = std::max(last_cmd, k);
  ASSERT_GT(last_cmd, range->first) << "the controllers were killed before the track";

  // After the controllers' last command: the hold, then the ramp after failsafe.hold_s of plant time,
  // and never a controller's torque again once the bridge's stand-in for a late command
  // (command_max_age_cycles; wall clock only, so a margin in lockstep) has expired.
  const bridge::BridgeConfig defaults;
  const auto max_age = static_cast<std::uint64_t>(defaults.logic.command_max_age_cycles);
  std::optional<std::uint64_t> hold, ramp;
  std::size_t from_controller_after = 0;
  for (auto it = run.torque.upper_bound(last_cmd); it != run.torque.end(); ++it) {
    const Torque& t = it->second;
    if (t.bridge_mode == msg::BRIDGE_FAILSAFE_HOLD && !hold) hold = it->first;
    if (t.bridge_mode == msg::BRIDGE_FAILSAFE_RAMP && hold && !ramp) ramp = it->first;
    if (it->first > last_cmd + max_age && (t.bridge_mode == msg::BRIDGE_APPLYING || t.source_controller_id != 0))
      ++from_controller_after;
  }
  ASSERT_TRUE(hold.has_value()) << "no failsafe hold after the last controller command (cycle " << last_cmd << ")";
  ASSERT_TRUE(ramp.has_value()) << "no failsafe ramp in the recording";
  const double hold_s = defaults.logic.failsafe_hold_s;
  const double hold_cycles = hold_s / 1e-3;   // the plant's 1 ms step
  std::printf("[ figures ] last controller command at cycle %llu; failsafe hold from %llu, ramp from %llu (%llu cycles; "
              "failsafe.hold_s %.3f s = %.0f cycles); %zu torque commands from a controller after the kill\n",
              static_cast<unsigned long long>(last_cmd), static_cast<unsigned long long>(*hold),
              static_cast<unsigned long long>(*ramp), static_cast<unsigned long long>(*ramp - *hold), hold_s,
              hold_cycles, from_controller_after);
  EXPECT_LT(*hold, *ramp);
  EXPECT_NEAR(static_cast<double>(*ramp - *hold), hold_cycles, kHoldToleranceFactor * hold_cycles);
  EXPECT_EQ(from_controller_after, 0u);
  // The supervisor saw it: fault after the kill.
  const bool fault = std::any_of(run.states.begin(), run.states.end(), [&](const auto& s) {
    return s.first >= last_cmd && s.second == msg::SYSTEM_FAULT;
  });
  EXPECT_TRUE(fault) << "no system_status in state fault after the kill";
}

// ---- the host profiles (no root needed) -------------------------------------------------------------

namespace xml = eprosima::fastrtps::xmlparser;

/// The participant profiles of one XML file, parsed by Fast DDS's own parser (not registered with
/// the factory, so both hosts' files, which define the same profile names, can be read in one process).
std::map<std::string, eprosima::fastrtps::ParticipantAttributes> participant_profiles(const fs::path& file) {
  xml::up_base_node_t root;
  if (xml::XMLParser::loadXML(file.string(), root) != xml::XMLP_ret::XML_OK || !root)
    throw std::runtime_error(file.string() + " does not parse");
  std::map<std::string, eprosima::fastrtps::ParticipantAttributes> found;
  const auto visit = [&](const auto& self, xml::BaseNode& node) -> void {
    if (node.getType() == xml::NodeType::PARTICIPANT) {
      auto& data = dynamic_cast<xml::DataNode<eprosima::fastrtps::ParticipantAttributes>&>(node);
      found[data.getAttributes().at("profile_name")] = *data.get();
    }
    for (const auto& child : node.getChildren()) self(self, *child);
  };
  visit(visit, *root);
  return found;
}

std::string address_of(const eprosima::fastrtps::rtps::Locator_t& locator) {
  return eprosima::fastrtps::rtps::IPLocator::ip_to_string(locator);
}

TEST(TwoHostProfiles, TheCommittedLabFilesAreTheGeneratorsOutput) {
  const fs::path src(CDCR_SOURCE_DIR);
  const fs::path out = fs::path(CDCR_MH_LOG_DIR) / "profiles-lab";
  std::error_code ec;
  fs::remove_all(out, ec);
  const auto gen = run_tool({"bash", (src / "deploy/hosts/make_host_profiles.sh").string(), "--out", out.string()});
  ASSERT_TRUE(gen.status.success()) << gen.output;
  for (const char* host : {"rig.xml", "workstation.xml"}) {
    const std::string committed = file_text(src / "deploy/hosts/lab" / host);
    ASSERT_FALSE(committed.empty()) << "deploy/hosts/lab/" << host << " is missing";
    EXPECT_EQ(file_text(out / host), committed)
        << "deploy/hosts/lab/" << host << " differs from make_host_profiles.sh's output with its defaults: "
        << "regenerate it (deploy/hosts/make_host_profiles.sh --out deploy/hosts/lab)";
  }
}

TEST(TwoHostProfiles, BothHostsParseWithServerClientAndPeersProfiles) {
  const fs::path out = fs::path(CDCR_MH_LOG_DIR) / "profiles-test";
  std::error_code ec;
  fs::remove_all(out, ec);
  const std::string rig_ip = "10.250.69.1", ws_ip = "10.250.69.2", port = "11911";
  const auto gen = run_tool({"bash", (fs::path(CDCR_SOURCE_DIR) / "deploy/hosts/make_host_profiles.sh").string(),
                             "--rig-ip", rig_ip, "--workstation-ip", ws_ip, "--server-port", port, "--out", out.string()});
  ASSERT_TRUE(gen.status.success()) << gen.output;
  // The lease the single-host profile uses (deploy/qos/cdcr_qos.xml): both hosts must use the same.
  const auto local = participant_profiles(CDCR_QOS_FILE);
  ASSERT_TRUE(local.contains("cdcr_local_udp"));
  const auto& local_disc = local.at("cdcr_local_udp").rtps.builtin.discovery_config;

  for (const auto& [host, own_ip] : {std::pair{std::string("rig"), rig_ip}, std::pair{std::string("workstation"), ws_ip}}) {
    SCOPED_TRACE(host);
    const auto profiles = participant_profiles(out / (host + ".xml"));
    ASSERT_TRUE(profiles.contains("cdcr_net_ds"));
    ASSERT_TRUE(profiles.contains("cdcr_net_peers"));
    EXPECT_EQ(profiles.contains("cdcr_discovery_server"), host == "rig");
    for (const auto& [name, attr] : profiles) {
      SCOPED_TRACE(name);
      // UDP only: no builtin transports (they would add SHM), one user transport.
      EXPECT_FALSE(attr.rtps.useBuiltinTransports);
      ASSERT_EQ(attr.rtps.userTransports.size(), 1u);
      const auto* udp = dynamic_cast<const eprosima::fastdds::rtps::UDPv4TransportDescriptor*>(
          attr.rtps.userTransports.front().get());
      ASSERT_NE(udp, nullptr) << "not a UDPv4 transport";
      EXPECT_EQ(udp->interfaceWhiteList, std::vector<std::string>{own_ip});
      EXPECT_GT(udp->maxInitialPeersRange, 4u) << "initial peers would reach participant ids 0..3 only";
      const auto& disc = attr.rtps.builtin.discovery_config;
      EXPECT_EQ(disc.leaseDuration, local_disc.leaseDuration);
      EXPECT_EQ(disc.leaseDuration_announcementperiod, local_disc.leaseDuration_announcementperiod);
    }
    const auto& client = profiles.at("cdcr_net_ds").rtps.builtin.discovery_config;
    EXPECT_EQ(client.discoveryProtocol, eprosima::fastrtps::rtps::DiscoveryProtocol_t::CLIENT);
    ASSERT_EQ(client.m_DiscoveryServers.size(), 1u);
    const auto& server = client.m_DiscoveryServers.front();
    ASSERT_EQ(server.metatrafficUnicastLocatorList.size(), 1u);
    const auto& locator = *server.metatrafficUnicastLocatorList.begin();
    EXPECT_EQ(address_of(locator), rig_ip);
    EXPECT_EQ(std::to_string(locator.port), port);
    const auto& peers = profiles.at("cdcr_net_peers").rtps.builtin;
    std::vector<std::string> peer_ips;
    for (const auto& l : peers.initialPeersList) peer_ips.push_back(address_of(l));
    EXPECT_EQ(peer_ips, (std::vector<std::string>{rig_ip, ws_ip}));
    EXPECT_EQ(peers.discovery_config.discoveryProtocol, eprosima::fastrtps::rtps::DiscoveryProtocol_t::SIMPLE);
    if (host == "rig") {
      const auto& s = profiles.at("cdcr_discovery_server").rtps;
      EXPECT_EQ(s.builtin.discovery_config.discoveryProtocol, eprosima::fastrtps::rtps::DiscoveryProtocol_t::SERVER);
      EXPECT_EQ(s.prefix, server.guidPrefix) << "the clients name another server prefix";
      ASSERT_EQ(s.builtin.metatrafficUnicastLocatorList.size(), 1u);
      EXPECT_EQ(*s.builtin.metatrafficUnicastLocatorList.begin(), locator);
    }
  }
}

// ---- systemd units and the install script (no root needed) -------------------------------------------

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t pos = text.find(from); pos != std::string::npos; pos = text.find(from, pos + to.size()))
    text.replace(pos, from.size(), to);
  return text;
}

// systemd-analyze verify on both units, rendered as install.sh does for a prefix whose bin/ is this
// build's (verify checks that ExecStart's executable exists) and a configuration folder holding the
// environment file: no complaint about our unit (verify exits 0 on many warnings, so the output counts).
TEST(TwoHostUnits, TheSystemdUnitsVerify) {
  if (!launch::resolve_executable("systemd-analyze", {})) GTEST_SKIP() << "no systemd-analyze in PATH (package systemd)";
  if (test_harness::kLaunchExe == nullptr) GTEST_SKIP() << "cdcr-launch is not built";
  const fs::path src(CDCR_SOURCE_DIR);
  const fs::path dir = fs::path(CDCR_MH_LOG_DIR) / "units";
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir / "etc/cdcr");
  const std::string bin_dir = fs::path(test_harness::kLaunchExe).parent_path().string() + "/";
  for (const char* role : {"rig", "workstation"}) {
    SCOPED_TRACE(role);
    const std::string unit_name = std::string("cdcr-") + role + ".service";
    std::string unit = file_text(src / "deploy/systemd" / unit_name);
    ASSERT_NE(unit.find("ExecStart=/usr/local/bin/cdcr-launch "), std::string::npos) << unit;
    ASSERT_NE(unit.find(std::string("EnvironmentFile=/etc/cdcr/") + role + ".env"), std::string::npos) << unit;
    ASSERT_NE(unit.find("Restart=on-failure"), std::string::npos);
    unit = replace_all(replace_all(unit, "/usr/local/bin/", bin_dir), "/etc/cdcr/", (dir / "etc/cdcr").string() + "/");
    fs::copy_file(src / "deploy/systemd" / (std::string(role) + ".env"), dir / "etc/cdcr" / (std::string(role) + ".env"),
                  fs::copy_options::overwrite_existing);
    const fs::path unit_file = dir / unit_name;
    std::ofstream(unit_file) << unit;
    const auto r = run_tool({"systemd-analyze", "verify", unit_file.string()}, 60s);
    std::printf("[ verify  ] %s: %s%s", unit_name.c_str(), r.status.describe().c_str(),
                r.output.empty() ? " (no output)\n" : ("\n" + r.output).c_str());
    EXPECT_TRUE(r.status.success()) << r.output;
    EXPECT_EQ(r.output.find(unit_name), std::string::npos) << r.output;
  }
}

TEST(TwoHostUnits, InstallScriptDryRunNamesEveryStepAndRefusesBadValues) {
  const fs::path script = fs::path(CDCR_SOURCE_DIR) / "deploy/systemd/install.sh";
  const fs::path prefix = fs::path(CDCR_MH_LOG_DIR) / "install-dry-run";
  const auto r = run_tool({"bash", script.string(), "--role", "rig", "--dry-run", "--build-dir", CDCR_BINARY_DIR,
                           "--prefix", prefix.string(), "--sysconfdir", (prefix / "etc").string(), "--unitdir",
                           (prefix / "units").string(), "--rig-ip", "10.1.2.3", "--workstation-ip", "10.1.2.4"});
  if (!r.status.success() && r.output.find("is not built") != std::string::npos)
    GTEST_SKIP() << "the service executables are not all built: " << r.output;
  ASSERT_TRUE(r.status.success()) << r.output;
  for (const std::string step : {"cmake --install", "make_host_profiles.sh", "10.1.2.3", "cdcr-rig.service", "rig.env",
                                 "systemd-analyze verify"})
    EXPECT_NE(r.output.find(step), std::string::npos) << "no '" << step << "' in\n" << r.output;
  EXPECT_FALSE(fs::exists(prefix)) << "--dry-run changed something";
  // --hardware: the drop-in with the hardware launch file and no automatic restart (rig only).
  const auto hw = run_tool({"bash", script.string(), "--role", "rig", "--hardware", "--dry-run", "--build-dir",
                            CDCR_BINARY_DIR, "--prefix", prefix.string(), "--sysconfdir", (prefix / "etc").string(),
                            "--unitdir", (prefix / "units").string()});
  ASSERT_TRUE(hw.status.success()) << hw.output;
  EXPECT_NE(hw.output.find("cdcr-rig.service.d/hardware.conf"), std::string::npos) << hw.output;
  const std::string dropin = file_text(fs::path(CDCR_SOURCE_DIR) / "deploy/systemd/cdcr-rig-hardware.conf");
  EXPECT_NE(dropin.find("\nExecStart=\n"), std::string::npos) << "the unit's ExecStart must be reset first";
  EXPECT_NE(dropin.find("/usr/local/share/cdcr/launch/rig_hardware.yaml"), std::string::npos) << dropin;
  EXPECT_TRUE(fs::is_regular_file(fs::path(CDCR_SOURCE_DIR) / "deploy/launch/rig_hardware.yaml"));
  EXPECT_NE(dropin.find("\nRestart=no\n"), std::string::npos) << dropin;
  const auto hw_workstation = run_tool({"bash", script.string(), "--role", "workstation", "--hardware", "--dry-run"});
  EXPECT_EQ(hw_workstation.status.code, 2) << hw_workstation.output;
  EXPECT_NE(hw_workstation.output.find("--hardware is for --role rig"), std::string::npos) << hw_workstation.output;
  const auto bad_role = run_tool({"bash", script.string(), "--role", "robot", "--dry-run"});
  EXPECT_EQ(bad_role.status.code, 2) << bad_role.output;
  EXPECT_NE(bad_role.output.find("'robot'"), std::string::npos) << bad_role.output;
  const auto bad_ip = run_tool({"bash", (fs::path(CDCR_SOURCE_DIR) / "deploy/hosts/make_host_profiles.sh").string(),
                                "--out", prefix.string(), "--rig-ip", "10.1.2"});
  EXPECT_EQ(bad_ip.status.code, 2) << bad_ip.output;
  EXPECT_NE(bad_ip.output.find("'10.1.2'"), std::string::npos) << bad_ip.output;
}

}  // namespace
}  // namespace cdcr::multihost
