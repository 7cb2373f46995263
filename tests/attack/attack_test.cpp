// The attack suite (issue 14, label attack): cdcr-rogue, a DDS participant built from the IDL alone
// (tests/attack/CMakeLists.txt), against the real services in lockstep, unsecured as the README
// starts them. After each attack the test asserts what the robot and the system did: the loop still
// runs on the same controller, no fallback, no failsafe, every torque finite and within the limit,
// and the true tip (ground truth) within kAttackPeakBound_cm of the reference; or, for an attack that
// cannot be told from a real command, a FAULT that names the cause. Domain 51.
//
// kAttackPeakBound_cm: the tracking error after an attack stays below it. Undisturbed, this loop's
// peak on the circle is 0.24 cm (docs/study.md, the lockstep demo); 1 cm is four times that, far below
// what any of the attacks did before the fixes (a wedge, a hold of 55 cycles, 300 N on one cable).

#include "recorder/recording.hpp"
#include "tests/support/harness.hpp"

namespace cdcr::attack {
namespace {

using namespace test_harness;
using namespace std::chrono_literals;
using launch::CommandResult;
using launch::ProcessSpec;

constexpr double kAttackPeakBound_cm = 1.0;
/// Plant time the loop must run on after an attack before the checks (1 s: issue 14's "running again
/// within 1 s of the attack ending").
constexpr std::uint64_t kAfterCycles = 1000;

class Attack : public SystemTest {
 protected:
  CommandResult rogue(const std::vector<std::string>& args) {
    std::vector<std::string> argv{CDCR_ROGUE_EXE, "--domain", std::to_string(system_->domain())};
    argv.insert(argv.end(), args.begin(), args.end());
    std::string text = "cdcr-rogue";
    for (const auto& a : args) text += " " + a;
    CommandResult r = launch::run_command(ProcessSpec{text, argv, system_->env(), {}}, 60s, [this] {
      observer_->poll();
      return true;
    });
    std::printf("[ rogue   ] %s -> %s\n%s", text.c_str(), r.status.describe().c_str(), r.output.c_str());
    return r;
  }
  std::string last_event() const { return std::string(dds::field_view(observer_->status.last_event())); }
};

TEST_F(Attack, ARogueParticipantFromTheIdlCannotWedgeTheLoopOrMoveTheRobot) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe, kRecorderExe);
  start_system(51, "lockstep");
  system_->start_default();
  // The recording must lose nothing to the attacks (issue 14): a recorder from the start.
  const fs::path recording = system_->log_dir() / "attack.mcap";
  system_->start("recorder", kRecorderExe, {"--out", recording.string()});
  wait_idle();
  // Long enough for every attack below to hit the tracked circle.
  run_until("circle", 0.2, {"--duration-s", "120"});
  if (HasFatalFailure()) return;
  const std::uint64_t attacks_start = observer_->newest_cycle;

  const std::string active_id = std::to_string(kIdA);
  const std::vector<std::vector<std::string>> attacks = {
      {"--attack", "reference-far"},   {"--attack", "motor-raw-far"},
      {"--attack", "motor-raw-time"},  {"--attack", "torque-far"},
      {"--attack", "cable-ahead", "--id", active_id, "--partition", "controller-fnitsmc-a"},
      {"--attack", "cable-nan", "--id", active_id, "--partition", "controller-fnitsmc-a"},
      // Another controller's partition (the one a stolen ann-b key may write in): refused, whatever it says.
      {"--attack", "cable-ahead", "--id", active_id, "--partition", "controller-ann-b"},
  };
  // Who drops the forged samples of a one-writer topic before they reach its cycle rule (the
  // services' readers, services/endpoint.hpp Writers::kOne): the rule itself stays behind it.
  const std::map<std::string, std::pair<std::string, std::string>> dropped_by = {
      {"reference-far", {"fnitsmc-a", "cdcr/reference"}},
      {"motor-raw-far", {"motor_bridge", "rig/motor_raw"}},
      {"motor-raw-time", {"motor_bridge", "rig/motor_raw"}},
      {"torque-far", {"plant", "rig/motor_torque_cmd"}},
  };
  for (const auto& attack : attacks) {
    const std::string name = attack[1];
    const auto dropper = dropped_by.find(name);
    const std::size_t drops0 =
        dropper == dropped_by.end() ? 0 : system_->foreign_drops_logged(dropper->second.first, dropper->second.second);
    // A command under an id its writer's partition does not name: refused by the bridge.
    const bool unbound = attack.size() >= 6 && attack[5] != "controller-fnitsmc-a";
    const std::string kUnboundLine = "refused: its writer's partition names";
    const std::size_t unbound0 = system_->lines_logged("motor_bridge", kUnboundLine);
    const std::uint64_t before = observer_->newest_cycle;
    const auto& ms0 = motor_state_at(before);
    const std::uint64_t fallbacks0 = ms0.fallbacks_total();
    const CommandResult r = rogue(attack);
    EXPECT_TRUE(r.status.success()) << name << ": the rogue's samples did not go out\n" << r.output;
    const std::uint64_t after = observer_->newest_cycle;
    ASSERT_TRUE(observer_->wait_for([&] { return observer_->newest_cycle >= after + kAfterCycles; }, 90s))
        << name << ": the loop stopped at cycle " << observer_->newest_cycle << "\n"
        << system_->report();
    EXPECT_TRUE(observer_->in_state(msg::SYSTEM_RUNNING)) << name << ": " << last_event();
    const msg::MotorState& ms = observer_->motor_state.rbegin()->second;
    EXPECT_EQ(ms.applied_controller_id(), kIdA) << name;
    EXPECT_EQ(ms.fallbacks_total(), fallbacks0) << name;
    EXPECT_EQ(ms.bridge_mode(), msg::BRIDGE_APPLYING) << name;
    const Stats e = stats(observer_->track_errors_cm(), before, observer_->newest_cycle);
    std::printf("[ figures ] %s: cycles %llu..%llu, tracking error mean %.4f peak %.4f cm (%zu cycles)\n",
                name.c_str(), static_cast<unsigned long long>(before),
                static_cast<unsigned long long>(observer_->newest_cycle), e.mean, e.max, e.n);
    EXPECT_GT(e.n, kAfterCycles / 2) << name << ": the test saw too few tracked cycles to judge";
    EXPECT_LE(e.max, kAttackPeakBound_cm) << name;
    if (unbound) {
      EXPECT_GT(system_->lines_logged("motor_bridge", kUnboundLine), unbound0)
          << name << " in " << attack[5] << ": the bridge did not refuse it\n" << system_->log_tail("motor_bridge");
    }
    if (dropper != dropped_by.end()) {
      EXPECT_GT(system_->foreign_drops_logged(dropper->second.first, dropper->second.second), drops0)
          << name << ": " << dropper->second.first << " did not drop the second writer's " << dropper->second.second
          << "\n" << system_->log_tail(dropper->second.first);
    }
  }
  expect_torques_sane();

  const std::uint64_t attacks_end = observer_->newest_cycle;

  // A request that names a file: refused, nothing of the file echoed, the run goes on.
  const CommandResult file = rogue({"--attack", "run-file"});
  EXPECT_TRUE(file.status.success()) << file.output;
  EXPECT_NE(file.output.find("reply result " + std::to_string(msg::RESULT_INVALID_ARGUMENT)), std::string::npos)
      << file.output;
  EXPECT_EQ(file.output.find("root:"), std::string::npos) << file.output;
  EXPECT_TRUE(observer_->in_state(msg::SYSTEM_RUNNING)) << last_event();

  // A forged e-stop, written 50 times over 0.1 s: the supervisor says its decision again after the
  // first and stops the robot safely when the bridge is e-stopped again, naming the cause.
  const CommandResult estop = rogue({"--attack", "estop", "--count", "50"});
  EXPECT_TRUE(estop.status.success()) << estop.output;
  ASSERT_TRUE(observer_->wait_for([&] { return observer_->in_state(msg::SYSTEM_FAULT); }, 30s))
      << "no FAULT after the forged e-stops: " << last_event() << "\n"
      << system_->report();
  EXPECT_NE(last_event().find("another writer of cdcr/active_controller"), std::string::npos)
      << last_event();
  expect_torques_sane();

  // Nothing lost from the recording: every cycle of the bridge's motor_state and torque from the
  // run's start to the last attack's end, each once, and no sequence or batch gap at the end.
  ASSERT_TRUE(system_->group().signal(system_->id("recorder"), SIGTERM));
  const launch::ExitStatus stopped = system_->group().wait(system_->id("recorder"), 30s);
  ASSERT_TRUE(stopped.success()) << stopped.describe() << "\n" << system_->log_tail("recorder");
  const recording::Recording rec = recording::read_recording(recording);
  EXPECT_NE(rec.end_summary.find("sequence_gaps=0 "), std::string::npos) << rec.end_summary;
  EXPECT_NE(rec.end_summary.find("batch_gaps=0 "), std::string::npos) << rec.end_summary;
  for (const char* topic : {"cdcr/motor_state", "rig/motor_torque_cmd"}) {
    const recording::Table* t = rec.find(topic);
    ASSERT_NE(t, nullptr) << topic << " not in the recording";
    const CycleCoverage c = coverage(cycle_counts(t), attacks_start, attacks_end);
    std::printf("[ figures ] recording of %s, cycles %llu..%llu: %zu missing, %zu twice (%zu rows)\n", topic,
                static_cast<unsigned long long>(attacks_start), static_cast<unsigned long long>(attacks_end),
                c.missing, c.twice, t->rows());
    EXPECT_EQ(c.missing, 0u) << topic;
    EXPECT_EQ(c.twice, 0u) << topic;
  }
}

}  // namespace
}  // namespace cdcr::attack
