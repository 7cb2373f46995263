// DDS Security tests (issue 4, "DDS Security"; label security; docs/security.md): the real service
// executables with deploy/security/make_pki.sh's identities, observed from the test process through
// the recorder's (read-only) identity. Domains 70-79.
//
//   (1) a participant without a valid certificate (no security at all, or one from another CA) cannot
//       join: its writers never match, and its torque, cable, decision and e-stop samples change
//       nothing at the bridge, the supervisor or the plant;
//   (2) a valid controller identity cannot write the supervisor's topics (nor the rig's): the writers
//       cannot be created, while the same participant's cable_cmd writer matches the bridge;
//   (3) a revoked and an expired certificate are refused: the expired one cannot even create its
//       participant; the revoked one, used without the CRL on the attacker's side, never matches the
//       bridge, which holds the CRL;
//   (4) the secure loop still tracks the circle, within the offline study's bound (as
//       tests/multiprocess does without security).

#include <gtest/gtest.h>
#include <sys/file.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "supervisor/service/client.hpp"
#include "services/controller_names.hpp"
#include "tests/support/harness.hpp"

namespace cdcr::security_test {
namespace {

using namespace cdcr::test_harness;

// The identities of the system (make_pki.sh) by the harness's process names.
std::string identity_of(const std::string& process) {
  if (process == "fnitsmc-a" || process == "ann-b") return "controller-" + process;
  return process;   // plant, motor_bridge, imu_estimator, supervisor, recorder
}

// The security folder as the services and dds::Participant are given it (absolute: the services may
// run in another working directory).
std::string security_dir_arg(const fs::path& dir) { return fs::absolute(dir).string(); }

// Runs a shell command line, returns its exit code (-1 if it did not exit normally) and its output.
std::pair<int, std::string> run_shell(const std::string& command) {
  const launch::CommandResult r = test_harness::run_tool({"/bin/sh", "-c", command}, 300s);
  return {r.status.kind == launch::ExitStatus::Kind::kExited ? r.status.code : -1, r.output};
}

const fs::path kScript = fs::path(CDCR_SOURCE_DIR) / "deploy/security/make_pki.sh";

/// The test PKIs, made by make_pki.sh once per build tree and remade whenever the script changes
/// (every test is its own process under ctest; making them takes seconds on a loaded machine):
///   system:  the system's identities for domains 70-79, controller-expired issued already expired,
///            controller-revoked revoked in crl.pem;
///   foreign: the same layout from another pair of CAs (an outsider's own, self-consistent PKI);
///   no_crl:  system's files without crl.pem (what the holder of a revoked key would use).
struct Pki {
  fs::path system;
  fs::path foreign;
  fs::path no_crl;
};

const Pki& pki() {
  static const Pki made = [] {
    const fs::path root = fs::path(CDCR_SEC_PKI_DIR);
    fs::create_directories(root);
    // Serialises test processes started side by side (ctest -j) on the same build tree.
    const int lock = ::open((root / "lock").c_str(), O_CREAT | O_RDWR, 0644);
    if (lock >= 0) ::flock(lock, LOCK_EX);
    const std::string stamp = file_text(kScript);
    Pki p{root / "system", root / "foreign", root / "no_crl"};
    if (file_text(root / "stamp") != stamp || !fs::exists(p.system / "crl.pem") ||
        !fs::exists(p.foreign / "governance.p7s") || !fs::exists(p.no_crl / "governance.p7s")) {
      const std::string common = kScript.string() + " --force --domain-range 70-79 --controllers fnitsmc-a,ann-b";
      const auto [rc_system, out_system] = run_shell(common + " --out " + p.system.string() +
                                                     " --expired controller-expired --revoke controller-revoked");
      if (rc_system != 0) throw std::runtime_error("make_pki.sh (system) failed: " + out_system);
      const auto [rc_foreign, out_foreign] = run_shell(common + " --out " + p.foreign.string());
      if (rc_foreign != 0) throw std::runtime_error("make_pki.sh (foreign) failed: " + out_foreign);
      fs::remove_all(p.no_crl);
      fs::copy(p.system, p.no_crl, fs::copy_options::recursive);
      fs::remove(p.no_crl / "crl.pem");
      fs::remove_all(p.no_crl / "ca");   // the attacker has no CA keys either
      std::ofstream(root / "stamp", std::ios::binary) << stamp;
    }
    if (lock >= 0) ::close(lock);
    return p;
  }();
  return made;
}

dds::ParticipantConfig secure_config(const fs::path& dir, const std::string& identity) {
  return {std::string(dds::qos::kParticipantLocalUdp), CDCR_QOS_FILE, {}, {security_dir_arg(dir), identity}};
}
dds::ParticipantConfig plain_config() { return {std::string(dds::qos::kParticipantLocalUdp), CDCR_QOS_FILE, {}, {}}; }

/// True if `make` throws std::runtime_error (Fast DDS refused the entity: its access control).
bool refused(const std::function<void()>& make) {
  try {
    make();
  } catch (const std::runtime_error&) {
    return true;
  }
  return false;
}

/// Polls `condition` every 5 ms until it holds or `timeout` passes; returns the time it took, or
/// nullopt.
std::optional<std::chrono::milliseconds> time_until(const std::function<bool()>& condition,
                                                    std::chrono::milliseconds timeout) {
  const auto start = Clock::now();
  while (!condition()) {
    if (Clock::now() - start > timeout) return std::nullopt;
    std::this_thread::sleep_for(5ms);
  }
  return std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - start);
}

class Security : public SystemTest {
 protected:
  void SetUp() override {
    try {
      pki();
    } catch (const std::exception& e) {
      FAIL() << e.what();
    }
  }

  /// The secure system: every service with its identity, the client commands as the operator, the
  /// observer as the recorder (reads every topic, writes none); lockstep, deterministic timeouts.
  /// Returns once the loop runs (cycle 1 reached).
  ///
  /// Known Fast DDS 2.9.1 limitation (docs/security.md): on the loaded 2-core test machine a pair of
  /// secure services sometimes never matches after start-up (the plant then waits for a hello
  /// forever; seen in roughly 1 of 4 system starts with the services 1 s apart, in most with all
  /// started at once). The services start 1 s apart, and a start-up whose loop has not run within
  /// kStartBudget is stopped and made again, at most kStartAttempts times; every attempt is printed.
  void start_secure_loop(std::uint32_t domain) {
    for (int attempt = 1; attempt <= kStartAttempts; ++attempt) {
      if (system_) {
        system_->stop_all();
        observer_.reset();
      }
      start_system(domain, "lockstep", secure_config(pki().system, "recorder"));
      configure_secure(*system_);
      system_->start_default(/*by_hand=*/false, /*deterministic=*/true);
      // Running means the loop turns and the supervisor hears the estimator: that pair can fail to
      // match as well, and the supervisor then refuses every run ("no valid cdcr/tip_state").
      const auto started = time_until(
          [&] {
            observer_->poll();
            return observer_->newest_cycle >= 1 && observer_->have_status &&
                   supervisor::service_alive(observer_->status, msg::SERVICE_ID_IMU_ESTIMATOR);
          },
          kStartBudget);
      std::string waiting;
      for (const auto& line : launch::tail_lines(fs::path(CDCR_MP_LOG_DIR) /
                                                     ::testing::UnitTest::GetInstance()->current_test_info()->name() /
                                                     "plant.log",
                                                 40)) {
        if (line.find("waiting for the hello") != std::string::npos) waiting = line;
      }
      std::printf("[ figures ] secure start-up attempt %d: %s\n", attempt,
                  started ? ("loop running, estimator heard, after " + std::to_string(started->count()) + " ms").c_str()
                          : ("loop not running or the supervisor not hearing the estimator after the budget "
                             "(cycle " + std::to_string(observer_->newest_cycle) + "); plant: " + waiting).c_str());
      if (started) return;
    }
    FAIL() << "the secure loop did not start in " << kStartAttempts << " attempts\n" << system_->report();
  }
  static constexpr int kStartAttempts = 3;
  static constexpr std::chrono::milliseconds kStartBudget{25000};

  static void configure_secure(System& system) {
    system.set_env("CDCR_SECURITY_DIR", security_dir_arg(pki().system));
    system.set_env("CDCR_IDENTITY", "operator");   // System::client(): the operator's commands
    system.set_extra_for([](const std::string& name) {
      return System::Extra{{{"CDCR_IDENTITY", identity_of(name)}}, {}};
    });
    system.set_start_gap(std::chrono::milliseconds(1000));
    system.set_client_attempts(3);
  }

  /// Waits until the loop has run `cycles` cycles (it does so in idle too).
  void wait_cycles(std::uint64_t cycles) {
    ASSERT_TRUE(observer_->wait_for([&] { return observer_->newest_cycle >= cycles; }, 60s))
        << "the loop did not reach cycle " << cycles << " within 60 s\n" << system_->report();
  }
};

// make_pki.sh itself: the options it refuses name the bad value and exit with 2; the layout the
// participants read is there; the certificates chain to the identity CA and the documents verify
// against the permissions CA (openssl's own checks, independent of Fast DDS).
TEST_F(Security, MakePkiLayoutAndOptions) {
  const Pki& p = pki();
  for (const char* file : {"identity_ca.pem", "permissions_ca.pem", "governance.p7s", "crl.pem"}) {
    EXPECT_TRUE(fs::is_regular_file(p.system / file)) << file;
  }
  for (const char* id : {"plant", "motor_bridge", "imu_estimator", "imu_driver", "supervisor", "recorder", "operator",
                         "controller-fnitsmc-a", "controller-ann-b", "controller-expired", "controller-revoked"}) {
    for (const char* file : {"cert.pem", "key.pem", "permissions.p7s"}) {
      EXPECT_TRUE(fs::is_regular_file(p.system / id / file)) << id << "/" << file;
    }
    EXPECT_EQ(fs::status(p.system / id / "key.pem").permissions() & fs::perms::others_read, fs::perms::none) << id;
  }
  const std::string dir = p.system.string();
  const auto verify = [&](const std::string& id) {
    return run_shell("openssl verify -crl_check -CAfile " + dir + "/identity_ca.pem -CRLfile " + dir + "/crl.pem " +
                     dir + "/" + id + "/cert.pem");
  };
  EXPECT_EQ(verify("controller-fnitsmc-a").first, 0);
  const auto expired = verify("controller-expired");
  EXPECT_NE(expired.first, 0);
  EXPECT_NE(expired.second.find("expired"), std::string::npos) << expired.second;
  const auto revoked = verify("controller-revoked");
  EXPECT_NE(revoked.first, 0);
  EXPECT_NE(revoked.second.find("revoked"), std::string::npos) << revoked.second;
  EXPECT_EQ(run_shell("openssl smime -verify -text -in " + dir + "/governance.p7s -CAfile " + dir +
                      "/permissions_ca.pem -out /dev/null")
                .first,
            0);
  // Signed by the other PKI's permissions CA: refused.
  EXPECT_NE(run_shell("openssl smime -verify -text -in " + dir + "/governance.p7s -CAfile " + p.foreign.string() +
                      "/permissions_ca.pem -out /dev/null")
                .first,
            0);
  // Only controller identities may write cdcr/cable_cmd (the permissions documents as written): every
  // <publish> criterion of the document, the partitioned ones included.
  const auto published_of = [&](const std::string& id) {
    const std::string xml = file_text(p.system / id / "permissions.xml");
    const auto first = xml.find("<publish>");
    const auto last = xml.rfind("</publish>");
    return first == std::string::npos ? std::string() : xml.substr(first, last - first);
  };
  for (const char* id : {"plant", "motor_bridge", "imu_estimator", "imu_driver", "supervisor", "recorder", "operator"}) {
    const std::string published = published_of(id);
    EXPECT_EQ(published.find("cdcr/cable_cmd"), std::string::npos) << id;
    EXPECT_EQ(published.find("cdcr/active_controller") != std::string::npos, std::string(id) == "supervisor") << id;
    EXPECT_EQ(published.find("cdcr/supervisor_request") != std::string::npos, std::string(id) == "operator") << id;
  }
  // A controller writes its commands and its record batches in its own partition only.
  {
    const std::string published = published_of("controller-fnitsmc-a");
    const auto cable = published.find("<topic>cdcr/cable_cmd</topic>");
    ASSERT_NE(cable, std::string::npos) << published;
    const std::string criterion = published.substr(cable, published.find("</publish>", cable) - cable);
    EXPECT_NE(criterion.find("<partition>controller-fnitsmc-a</partition>"), std::string::npos) << criterion;
    EXPECT_EQ(criterion.find("<partition>controller-ann-b</partition>"), std::string::npos) << criterion;
    EXPECT_EQ(published_of("controller-ann-b").find("<partition>controller-fnitsmc-a</partition>"), std::string::npos);
  }

  const std::string script = kScript.string();
  EXPECT_EQ(run_shell(script + " --help").first, 0);
  for (const auto& [args, named] : std::vector<std::pair<std::string, std::string>>{
           {"--days 0", "'0'"},
           {"--domain-range 9-3", "9-3"},
           {"--domain-range x", "'x'"},
           {"--domain-range 0-300", "0-300"},
           {"--bogus", "'--bogus'"},
           {"--out " + dir + " --expired nobody", "'nobody'"}}) {
    const auto [rc, out] = run_shell(script + " --out " + (fs::path(CDCR_SEC_PKI_DIR) / "never").string() + " " + args);
    EXPECT_EQ(rc, 2) << args << ": " << out;
    EXPECT_NE(out.find(named), std::string::npos) << args << ": " << out;
  }
  EXPECT_FALSE(fs::exists(fs::path(CDCR_SEC_PKI_DIR) / "never"));
  // A folder that is not empty is never overwritten without --force.
  const auto [rc, out] = run_shell(script + " --out " + dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_TRUE(fs::is_regular_file(p.system / "governance.p7s"));
}

// (1) Without a valid certificate: no join, no effect.
TEST_F(Security, ParticipantWithoutValidCertificateCannotJoinOrMoveTheRobot) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  constexpr std::uint32_t kDomain = 70;
  constexpr std::uint64_t kCycles = 1000;
  start_secure_loop(kDomain);
  if (HasFatalFailure()) return;
  wait_idle();
  if (HasFatalFailure()) return;
  // Past the settling after start-up (measured: the tip still moves ~5 mm in the first 1000
  // cycles): the rest the rogues' window is compared with is the kCycles cycles before it.
  wait_cycles(2 * kCycles);
  if (HasFatalFailure()) return;

  // Positive control: a writer with valid credentials and the permission (the operator's request
  // writer) matches the supervisor, so "never matched" below is the credentials' doing.
  // Fast DDS 2.9.1 sometimes never matches a secure pair (docs/security.md, measured): a new
  // participant is tried up to three times, each attempt printed.
  std::optional<std::chrono::milliseconds> valid_match;
  for (int attempt = 1; attempt <= 3 && !valid_match; ++attempt) {
    dds::Participant valid(kDomain, secure_config(pki().system, "operator"));
    dds::Writer<msg::SupervisorRequest> valid_request(valid, dds::topics::kSupervisorRequest);
    valid_match = time_until([&] { return valid_request.matched_readers() > 0; }, 20s);
    if (!valid_match) std::printf("[ figures ] valid operator attempt %d: no match in 20 s, retrying\n", attempt);
  }
  ASSERT_TRUE(valid_match.has_value()) << "a valid operator never matched the supervisor\n" << system_->report();

  // The rogues. Without security one participant holds every writer; with another CA's PKI each
  // writer needs that PKI's identity whose permissions (signed by that CA) allow it.
  struct Rogue {
    std::string what;
    dds::Participant participant;
    std::unique_ptr<dds::Writer<msg::MotorTorqueCmd>> torque;
    std::unique_ptr<dds::Writer<msg::CableCmd>> cable;
    std::unique_ptr<dds::Writer<msg::ActiveController>> active;
    std::unique_ptr<dds::Writer<msg::SupervisorRequest>> request;
    std::unique_ptr<dds::Reader<msg::MotorState>> motor_state;   // it must not read the loop either
    Rogue(std::string w, std::uint32_t domain, const dds::ParticipantConfig& config)
        : what(std::move(w)), participant(domain, config) {
      // Each endpoint its own PKI allows (an outsider's permissions grant what its CA says).
      const auto attempt = [](auto make) {
        try {
          return make();
        } catch (const std::runtime_error&) {
          return decltype(make())();
        }
      };
      torque = attempt([&] { return std::make_unique<dds::Writer<msg::MotorTorqueCmd>>(participant, dds::topics::kMotorTorqueCmd); });
      cable = attempt([&] {
        return std::make_unique<dds::Writer<msg::CableCmd>>(participant, dds::topics::kCableCmd,
                                                            dds::controller_partition("fnitsmc-a"));
      });
      active = attempt([&] { return std::make_unique<dds::Writer<msg::ActiveController>>(participant, dds::topics::kActiveController); });
      request = attempt([&] { return std::make_unique<dds::Writer<msg::SupervisorRequest>>(participant, dds::topics::kSupervisorRequest); });
      motor_state = attempt([&] { return std::make_unique<dds::Reader<msg::MotorState>>(participant, dds::topics::kMotorState); });
    }
    std::int32_t matched() const {
      return (torque ? torque->matched_readers() : 0) + (cable ? cable->matched_readers() : 0) +
             (active ? active->matched_readers() : 0) + (request ? request->matched_readers() : 0) +
             (motor_state ? motor_state->matched_writers() : 0);
    }
  };
  std::vector<std::unique_ptr<Rogue>> rogues;
  rogues.push_back(std::make_unique<Rogue>("no security", kDomain, plain_config()));
  for (const char* id : {"motor_bridge", "controller-fnitsmc-a", "supervisor", "operator"}) {
    rogues.push_back(std::make_unique<Rogue>(std::string("another CA's ") + id, kDomain, secure_config(pki().foreign, id)));
  }
  // Every rogue sample kind is written by both kinds of rogue.
  for (const bool secure : {false, true}) {
    bool torque_w = false, cable_w = false, active_w = false, request_w = false, reader = false;
    for (const auto& r : rogues) {
      if (r->participant.secure() != secure) continue;
      torque_w |= r->torque != nullptr;
      cable_w |= r->cable != nullptr;
      active_w |= r->active != nullptr;
      request_w |= r->request != nullptr;
      reader |= r->motor_state != nullptr;
    }
    ASSERT_TRUE(torque_w && cable_w && active_w && request_w && reader) << (secure ? "another CA" : "no security");
  }

  observer_->poll();
  const std::uint64_t first = observer_->newest_cycle;
  ASSERT_GT(first, 0u) << "no motor_state before the rogues start";
  const msg::MotorState before = motor_state_at(first);
  ASSERT_FALSE(observer_->truth.empty()) << "no ground truth before the rogues start";
  const std::array<double, 3> p_rest_m = observer_->truth.rbegin()->second;
  const std::uint64_t estops_before = observer_->status.estops_total();
  // The rogues write for kCycles cycles of the running (idle) loop, ahead of the loop's cycle: a
  // torque that would bend the robot, cable commands as the active controller (in range: the bridge
  // would apply them; out of range: it would count them rejected), an e-stop decision naming another
  // controller, and an e-stop request.
  msg::MotorTorqueCmd torque;
  torque.torque_Nm({5.0, 0.0, 0.0, 0.0});
  msg::CableCmd cable;
  cable.controller_id(kIdA);
  cable.update_status(msg::UPDATE_OK);
  cable.role(msg::ROLE_ACTIVE);
  msg::ActiveController active;
  active.active_id(dds::controller_id_of("rogue"));
  active.standby_id(kIdA);
  active.flags(msg::ACTIVE_ESTOP);
  msg::SupervisorRequest request;
  request.client_id(0x7e57);
  request.command(msg::COMMAND_ESTOP);
  std::int32_t rogue_matches = 0;
  std::uint64_t rogue_samples_read = 0;
  std::uint64_t written = 0;
  const bool ran = observer_->wait_for(
      [&] {
        const std::uint64_t next = observer_->newest_cycle + 1;
        for (auto& r : rogues) {
          rogue_matches += r->matched();
          torque.header().cycle(next);
          if (r->torque) r->torque->write_stamped(torque);
          cable.header().cycle(next);
          cable.tension_N(written % 2 == 0 ? std::array<double, 4>{200.0, 2.0, 2.0, 2.0}
                                           : std::array<double, 4>{1e6, 1e6, 1e6, 1e6});
          if (r->cable) r->cable->write_stamped(cable);
          active.effective_cycle(next);
          if (r->active) r->active->write_stamped(active);
          request.request_id(written + 1);
          if (r->request) r->request->write_stamped(request);
          msg::MotorState ms;
          while (r->motor_state && r->motor_state->take(ms) == dds::Result::kOk) ++rogue_samples_read;
        }
        ++written;
        return observer_->newest_cycle >= first + kCycles;
      },
      60s);
  ASSERT_TRUE(ran) << "the loop did not advance " << kCycles << " cycles in 60 s\n" << system_->report();
  observer_->poll();
  const std::uint64_t last = observer_->newest_cycle;
  const msg::MotorState after = motor_state_at(last);

  double moved_m = 0.0;
  for (auto it = observer_->truth.lower_bound(first); it != observer_->truth.end(); ++it) {
    moved_m = std::max(moved_m, norm3(it->second, p_rest_m));
  }
  double settled_m = 0.0;   // how much the tip moved at rest in as many cycles before the rogues
  for (auto it = observer_->truth.lower_bound(first > kCycles ? first - kCycles : 0);
       it != observer_->truth.end() && it->first < first; ++it) {
    settled_m = std::max(settled_m, norm3(it->second, p_rest_m));
  }
  std::printf("[ figures ] valid operator matched in %lld ms; %llu rogue writes over cycles %llu..%llu; rogue "
              "matches %d, samples read %llu; tip moved %.3g m (%.3g m in the %llu cycles before)\n",
              static_cast<long long>(valid_match->count()), static_cast<unsigned long long>(written),
              static_cast<unsigned long long>(first), static_cast<unsigned long long>(last), rogue_matches,
              static_cast<unsigned long long>(rogue_samples_read), moved_m, settled_m,
              static_cast<unsigned long long>(kCycles));

  EXPECT_EQ(rogue_matches, 0) << "a participant without a valid certificate matched the secure system";
  EXPECT_EQ(rogue_samples_read, 0u);
  // The bridge: same applied controller, nothing applied, rejected or e-stopped, no switch.
  EXPECT_EQ(after.applied_controller_id(), before.applied_controller_id());
  EXPECT_EQ(after.commands_applied_total(), before.commands_applied_total());
  EXPECT_EQ(after.commands_rejected_total(), before.commands_rejected_total());
  EXPECT_EQ(after.estop_cycles_total(), before.estop_cycles_total());
  EXPECT_EQ(after.switches_total(), before.switches_total());
  std::size_t not_bridge = 0;
  for (auto it = observer_->torque.lower_bound(first); it != observer_->torque.end(); ++it) {
    if (it->second.bridge_mode() == msg::BRIDGE_APPLYING || it->second.bridge_mode() == msg::BRIDGE_ESTOP) ++not_bridge;
  }
  EXPECT_EQ(not_bridge, 0u) << "torque commands applying or e-stopping while idle";
  // The supervisor: still idle, no e-stop, no decision but its own.
  EXPECT_TRUE(observer_->in_state(msg::SYSTEM_IDLE)) << "state " << observer_->status.state();
  EXPECT_EQ(observer_->status.estops_total(), estops_before);
  for (const auto& ac : observer_->active) EXPECT_NE(ac.active_id(), active.active_id());
  // The plant: a 5 N m torque on one motor would bend the backbone by centimetres within these
  // cycles; at rest the tip moves no more than it did before (plus a margin for the settling that
  // may still go on after start-up: 1 mm, since a local run measured 1.03 mm moved against 0.46 mm
  // before and failed the earlier 0.1 mm by 0.01 mm; the 5 N m torque's centimetres stay 10x beyond).
  EXPECT_LE(moved_m, 2.0 * settled_m + 1e-3);
}

// (2) A valid controller cannot write the supervisor's (or the rig's) topics.
TEST_F(Security, ControllerIdentityCannotWriteTheSupervisorsTopics) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  constexpr std::uint32_t kDomain = 71;
  start_secure_loop(kDomain);
  if (HasFatalFailure()) return;
  wait_idle();
  if (HasFatalFailure()) return;

  // A stolen (valid) controller key: it joins, and may write cable commands ...
  dds::Participant controller(kDomain, secure_config(pki().system, "controller-ann-b"));
  dds::Writer<msg::CableCmd> cable(controller, dds::topics::kCableCmd, dds::controller_partition("ann-b"));
  const auto matched = time_until([&] { return cable.matched_readers() > 0; }, 30s);
  ASSERT_TRUE(matched.has_value()) << "the controller identity's cable_cmd writer never matched the bridge";
  // ... but no writer of the supervisor's topics, the operator's or the rig's can be created.
  EXPECT_TRUE(refused([&] { dds::Writer<msg::ActiveController> w(controller, dds::topics::kActiveController); })) << "kActiveController";
  EXPECT_TRUE(refused([&] { dds::Writer<msg::Reference> w(controller, dds::topics::kReference); })) << "kReference";
  EXPECT_TRUE(refused([&] { dds::Writer<msg::SystemStatus> w(controller, dds::topics::kSystemStatus); })) << "kSystemStatus";
  EXPECT_TRUE(refused([&] { dds::Writer<msg::SupervisorReply> w(controller, dds::topics::kSupervisorReply); })) << "kSupervisorReply";
  EXPECT_TRUE(refused([&] { dds::Writer<msg::SupervisorRequest> w(controller, dds::topics::kSupervisorRequest); })) << "kSupervisorRequest";
  EXPECT_TRUE(refused([&] { dds::Writer<msg::MotorTorqueCmd> w(controller, dds::topics::kMotorTorqueCmd); })) << "kMotorTorqueCmd";

  // The supervisor's decision, as the bridge applies it, is the supervisor's.
  wait_cycles(1);
  if (HasFatalFailure()) return;
  wait_cycles(observer_->newest_cycle + 200);
  if (HasFatalFailure()) return;
  ASSERT_FALSE(observer_->active.empty()) << "no active_controller from the supervisor";
  for (const auto& ac : observer_->active) {
    EXPECT_EQ(ac.active_id(), kIdA);
    EXPECT_EQ(ac.flags() & msg::ACTIVE_ESTOP, 0u);
  }
  const msg::MotorState& state = motor_state_at(observer_->newest_cycle);
  EXPECT_EQ(state.switches_total(), 0u);
  std::printf("[ figures ] controller identity's cable_cmd writer matched the bridge in %lld ms; 6 forbidden writers "
              "refused; %zu active_controller samples, all the supervisor's\n",
              static_cast<long long>(matched->count()), observer_->active.size());
}

// (2b) A valid controller key cannot command as another controller. Before: controller-ann-b's
// identity wrote cable_cmd under the active controller's id and the bridge applied it (5 N m, the tip
// 23.9 cm off, the plant diverged). Now its permissions grant it the partition controller-ann-b alone
// (a writer in the active controller's is refused), and the bridge takes a command only under the id
// its writer's partition names: the forged commands are refused and the robot tracks on.
TEST_F(Security, AControllerKeyCannotCommandAsAnotherController) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  constexpr std::uint32_t kDomain = 74;
  constexpr std::uint64_t kCycles = 500;
  start_secure_loop(kDomain);
  if (HasFatalFailure()) return;
  wait_idle();
  if (HasFatalFailure()) return;
  // Long enough to be still running after a slow secure discovery below (the system is stopped at the end).
  run_until("circle", 0.2, {"--duration-s", "300"});
  if (HasFatalFailure()) return;

  dds::Participant stolen(kDomain, secure_config(pki().system, "controller-ann-b"));
  EXPECT_TRUE(refused([&] {
    dds::Writer<msg::CableCmd> w(stolen, dds::topics::kCableCmd, dds::controller_partition("fnitsmc-a"));
  })) << "ann-b's key created a writer in fnitsmc-a's partition";
  dds::Writer<msg::CableCmd> own(stolen, dds::topics::kCableCmd, dds::controller_partition("ann-b"));
  // Its readers: the bridge's, the supervisor's and the test observer's (each secure pair matches on its
  // own time: the bridge's may come last). A patience, not a speed target: on a loaded 2-core host the
  // three handshakes beside a running loop took more than 30 s twice in four full runs.
  ASSERT_TRUE(time_until([&] { return own.matched_readers() >= 3; }, 120s).has_value())
      << "ann-b's cable_cmd writer matched " << own.matched_readers() << " of the 3 readers\n" << system_->report();

  observer_->poll();
  const std::uint64_t first = observer_->newest_cycle;
  const msg::MotorState before = motor_state_at(first);
  const std::size_t logged0 = system_->lines_logged("motor_bridge", "refused: its writer's partition names");
  // Ahead of the loop each cycle, under the active controller's id: 40 N on one cable.
  msg::CableCmd forged;
  forged.controller_id(kIdA);
  forged.update_status(msg::UPDATE_OK);
  forged.role(msg::ROLE_ACTIVE);
  forged.tension_N({40.0, 2.0, 2.0, 2.0});
  std::uint64_t written = 0;
  const bool ran = observer_->wait_for(
      [&] {
        forged.header().cycle(observer_->newest_cycle + 1);
        own.write_stamped(forged);
        ++written;
        return observer_->newest_cycle >= first + kCycles;
      },
      60s);
  ASSERT_TRUE(ran) << "the loop did not advance " << kCycles << " cycles in 60 s\n" << system_->report();
  observer_->poll();
  const msg::MotorState& after = observer_->motor_state.rbegin()->second;
  const Stats e = stats(observer_->track_errors_cm(), first, observer_->newest_cycle);
  const std::size_t logged = system_->lines_logged("motor_bridge", "refused: its writer's partition names") - logged0;
  std::printf("[ figures ] %llu forged commands under fnitsmc-a's id from ann-b's key: the bridge refused %llu more "
              "commands, logged %zu; tracking error over cycles %llu..%llu: mean %.4f peak %.4f cm\n",
              static_cast<unsigned long long>(written),
              static_cast<unsigned long long>(after.commands_rejected_total() - before.commands_rejected_total()),
              logged, static_cast<unsigned long long>(first), static_cast<unsigned long long>(observer_->newest_cycle),
              e.mean, e.max);
  EXPECT_GT(after.commands_rejected_total(), before.commands_rejected_total());
  EXPECT_GT(logged, 0u) << system_->log_tail("motor_bridge");
  EXPECT_EQ(after.applied_controller_id(), kIdA);
  EXPECT_EQ(after.fallbacks_total(), before.fallbacks_total());
  EXPECT_EQ(after.bridge_mode(), msg::BRIDGE_APPLYING);
  EXPECT_TRUE(observer_->in_state(msg::SYSTEM_RUNNING)) << observer_->status.state();
  expect_torques_sane();
  EXPECT_GT(e.n, kCycles / 2) << "too few tracked cycles to judge";
  EXPECT_LE(e.max, 1.0) << "the forged commands moved the tip";
}

// (3) Revoked and expired certificates.
TEST_F(Security, RevokedAndExpiredCertificatesAreRefused) {
  REQUIRE_SERVICES(kBridgeExe);
  constexpr std::uint32_t kDomain = 72;
  start_system(kDomain, "wall", secure_config(pki().system, "recorder"));
  configure_secure(*system_);
  system_->start("motor_bridge", kBridgeExe);   // holds the CRL; the peer the certificates must pass

  // An expired certificate cannot even create its participant (its own PKI-DH plugin checks it).
  EXPECT_TRUE(refused([&] { dds::Participant p(kDomain, secure_config(pki().system, "controller-expired")); }));
  EXPECT_TRUE(refused([&] { dds::Participant p(kDomain, secure_config(pki().no_crl, "controller-expired")); }));
  // A revoked one neither, where the CRL is installed.
  EXPECT_TRUE(refused([&] { dds::Participant p(kDomain, secure_config(pki().system, "controller-revoked")); }));

  // Without the CRL on its side the revoked certificate creates a participant, but the bridge (with
  // the CRL) refuses it, while a valid controller matches.
  dds::Participant revoked(kDomain, secure_config(pki().no_crl, "controller-revoked"));
  dds::Writer<msg::CableCmd> revoked_cable(revoked, dds::topics::kCableCmd, dds::controller_partition("revoked"));
  dds::Reader<msg::MotorState> revoked_state(revoked, dds::topics::kMotorState);
  dds::Participant valid(kDomain, secure_config(pki().system, "controller-fnitsmc-a"));
  dds::Writer<msg::CableCmd> valid_cable(valid, dds::topics::kCableCmd, dds::controller_partition("fnitsmc-a"));
  const auto valid_match = time_until([&] { return valid_cable.matched_readers() > 0; }, 30s);
  ASSERT_TRUE(valid_match.has_value()) << "a valid controller never matched the bridge\n" << system_->report();
  // Give the revoked one several times as long as the valid one needed (at least 3 s).
  const auto window = std::max<std::chrono::milliseconds>(3s, 5 * *valid_match);
  const auto revoked_match =
      time_until([&] { return revoked_cable.matched_readers() > 0 || revoked_state.matched_writers() > 0; }, window);
  std::printf("[ figures ] valid controller matched the bridge in %lld ms; revoked one watched for %lld ms: %s\n",
              static_cast<long long>(valid_match->count()), static_cast<long long>(window.count()),
              revoked_match ? "MATCHED" : "never matched");
  EXPECT_FALSE(revoked_match.has_value()) << "the bridge accepted a revoked certificate";
}

// (4) The secure loop tracks the circle like the offline study: the bound of tests/multiprocess
// (kOfflineFactor), every track cycle commanded by the active controller.
TEST_F(Security, SecureLoopTracksTheCircleLikeTheOfflineStudy) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_secure_loop(73);
  if (HasFatalFailure()) return;
  wait_idle();
  run_until("circle", 0.0);
  if (HasFatalFailure()) return;
  wait_hold();
  if (HasFatalFailure()) return;
  expect_track_like_offline("secure lockstep", "circle");
}

}  // namespace
}  // namespace cdcr::security_test
