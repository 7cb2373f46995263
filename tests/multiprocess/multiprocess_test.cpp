// Multi-process tests of issue 3 ("Done when"): the real service executables, each test on its own
// DDS domain (40-59), observed from the test process with the services/ readers.
//
// Documented bounds, calibrated on repeated runs of this suite on the shared 2-core machine (load
// average 7-8); every figure is printed as "[ figures ]". The fault-free lockstep tests run with
// deploy/launch/lockstep_deterministic.yaml and start at kStartCycle, so their figures are the same
// on every run; the margins are for code changes, not for noise.
//   kFallbackCycles        cycles from the killed controller's last cable_cmd to the first torque
//                          command from the standby: the bridge's fallback_after_cycles (3) plus the
//                          handover cycle; measured 4 (3 runs), bound 6.
//   kSwitchJumpFactor      a switch's torque step, per motor, is at most this times the largest
//                          per-cycle step of the kWindow cycles before it, plus kSwitchJumpFloor_Nm;
//                          measured 0.00039 N m against 0.00855 N m (ratio 0.046; 0.00009 / 0.00418
//                          with a start at cycle 3000): bound 0.5 x + 0.001 N m (13x the jump).
//   kSwitchLateCycles      first cycle with the new controller's torque - effective cycle: measured 0.
//   kEventPeakBound_cm     the tracking error after an event (switch, fallback, rogue samples) stays
//                          below this; measured peaks 3.9-5.3 cm: bound 6.5 cm (22 % over 5.32).
//   kOfflineFactor         mean tracking error (track segment) within this factor of the offline
//                          study's result for the same controller, trajectory and feedback.
//   kMcapSmallerFactor     the demo's MCAP recording is at least this many times smaller than the text
//                          format of the same samples: measured 2.36 (14.0 MB against 33.0 MB; the
//                          payload is 21 MB of CDR, mostly doubles); bound 2, which a writer that
//                          stopped compressing (about 1.1) fails.

#include <fstream>
#include <iterator>
#include <sstream>

#include "services/record_batch.hpp"
#include "recorder/recording.hpp"
#include "services/controller_names.hpp"
#include "tests/support/harness.hpp"
#include "tests/support/mcap_reference.hpp"

namespace cdcr::multiprocess {
namespace {

using namespace test_harness;
using namespace std::chrono_literals;
namespace fs = std::filesystem;
using launch::CommandResult;
using launch::ExitStatus;
using launch::ProcessGroup;
using launch::ProcessSpec;

constexpr std::uint64_t kFallbackCycles = 6;
constexpr double kSwitchJumpFactor = 0.5;
constexpr double kSwitchJumpFloor_Nm = 0.001;
constexpr std::uint64_t kSwitchLateCycles = 2;
// An absolute bound: the error varies along the circle, so a comparison with the cycles just before
// the event says little. Measured peaks after the events: switch 4.99 (3.92), fallback 4.40-5.32,
// rogue samples 4.21-5.32 cm; the offline ANN-FNITSMC circle peak under estimate feedback is 5.17 cm.
constexpr double kEventPeakBound_cm = 6.5;
constexpr std::uint64_t kWindow = 500;
constexpr double kMcapSmallerFactor = 2.0;

using MultiProcess = SystemTest;


// (1) Lockstep: the whole loop tracks the circle and the spiral; mean error within kOfflineFactor of
// the offline study for the same controller (fnitsmc), trajectory and feedback (estimate, 1 kHz).
TEST_F(MultiProcess, LockstepTracksTheCircleLikeTheOfflineStudy) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  expect_tracks_like_offline(40, "circle");
}

TEST_F(MultiProcess, LockstepTracksTheSpiralLikeTheOfflineStudy) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  expect_tracks_like_offline(48, "spiral");
}

// (2) A mid-run switch: zero cycles without a command, a bounded command jump, no error spike.
TEST_F(MultiProcess, MidRunSwitchIsBumplessWithNoCycleWithoutCommand) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(41, "lockstep");
  system_->start_default(/*by_hand=*/false, /*deterministic=*/true);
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
  EXPECT_LE(*applied - effective, kSwitchLateCycles);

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
  // From the killed controller's last command (the test's own view of "when" lags the plant by the
  // cycles in flight, which depend on the load).
  const auto& a_cmds = observer_->cable_cmd[kIdA];
  const std::uint64_t last_a = a_cmds.empty() ? kill_cycle : a_cmds.rbegin()->first;
  std::printf("[ figures ] fallback: kill at cycle >= %llu, last fnitsmc-a command %llu, standby applied from cycle %llu "
              "(%llu cycles after the last command, %llu after the kill was seen)\n",
              static_cast<unsigned long long>(kill_cycle), static_cast<unsigned long long>(last_a),
              static_cast<unsigned long long>(*fallback_cycle), static_cast<unsigned long long>(*fallback_cycle - last_a),
              static_cast<unsigned long long>(*fallback_cycle - kill_cycle));
  EXPECT_LE(*fallback_cycle - last_a, kFallbackCycles);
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

// (3c) Issue 14: kill -9 of the plant and a new one, in lockstep. The new plant waited for hellos
// for ever (the services had said theirs once), and the bridge would have ignored its cycles until
// they passed the old count. Now every service says hello again to the new reader of its acks, the
// loop cycles from 1 again, and the supervisor FAULTs the run that the restart broke, naming it.
TEST_F(MultiProcess, APlantRestartInLockstepCyclesAgainAndFaultsTheBrokenRun) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(48, "lockstep");
  system_->start_default();
  wait_idle();
  run_circle_until(0.5);
  killed_ = true;
  ASSERT_TRUE(system_->group().signal(system_->id("plant"), SIGKILL));
  ASSERT_FALSE(system_->group().wait(system_->id("plant"), 10s).running());
  const std::uint64_t kill_cycle = observer_->newest_cycle;
  const std::uint64_t killed_ns = monotonic_ns();   // the services' stamps use the same clock
  ASSERT_GT(kill_cycle, 300u);
  system_->start("plant_2", kPlantExe);
  system_->track(shm_);
  // The bridge's motor_state of the new plant's cycles: cycle 1 again, then on.
  constexpr std::uint64_t kNewCycles = 200;
  std::uint64_t first_new = 0, newest_new = 0;
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        system_->track(shm_);
        for (const auto& [k, ms] : observer_->motor_state)
          if (ms.header().stamp_ns() > killed_ns && k < kill_cycle) {
            if (first_new == 0 || k < first_new) first_new = k;
            newest_new = std::max(newest_new, k);
          }
        return newest_new >= kNewCycles && observer_->in_state(msg::SYSTEM_FAULT);
      },
      60s))
      << "the new plant did not cycle (newest new cycle " << newest_new << ") or no FAULT\n"
      << system_->log_tail("plant_2") << system_->log_tail("motor_bridge") << system_->log_tail("supervisor");
  EXPECT_EQ(first_new, 1u) << "the new plant's cycles, from the bridge's motor_state";
  const std::string event(dds::field_view(observer_->status.last_event()));
  EXPECT_NE(event.find("the plant restarted"), std::string::npos) << event;
  std::printf("[ figures ] plant killed at cycle >= %llu; the new plant's cycles reached %llu; supervisor: %s\n",
              static_cast<unsigned long long>(kill_cycle), static_cast<unsigned long long>(newest_new), event.c_str());
}

// (3d) Issue 14: kill -9 of the supervisor mid-run, and a new one. Meanwhile the controllers have no
// reference: the loop cycles on and the robot is held still. The new supervisor starts idle and
// keeps the controller the bridge applies (ann-b, after a switch), although its command line names
// fnitsmc-a: it must not switch the robot back on start-up. Then a new run tracks. A recorder runs
// throughout: it loses nothing but the killed supervisor's last unsent batch of references.
TEST_F(MultiProcess, ASupervisorRestartHoldsTheRobotKeepsTheAppliedControllerAndRunsAgain) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe, kRecorderExe);
  start_system(52, "lockstep");
  const fs::path recording = system_->log_dir() / "recording.mcap";
  system_->start("recorder", kRecorderExe, {"--out", recording.string()});
  system_->start_default();
  wait_idle();
  run_circle_until(0.5);
  ASSERT_TRUE(system_->client({"switch", "ann-b", "--timeout-s", "60"}, kRunBudget, observer_.get()).status.success())
      << system_->report();
  ASSERT_TRUE(observer_->wait_for(
      [&] { return !observer_->torque.empty() && observer_->torque.rbegin()->second.source_controller_id() == kIdB; },
      30s))
      << "the bridge never applied ann-b\n"
      << system_->report();
  killed_ = true;
  ASSERT_TRUE(system_->group().signal(system_->id("supervisor"), SIGKILL));
  ASSERT_FALSE(system_->group().wait(system_->id("supervisor"), 10s).running());
  observer_->poll();
  const std::uint64_t kill_cycle = observer_->newest_cycle;
  const std::uint64_t switches_before = motor_state_at(kill_cycle).switches_total();

  // Without a supervisor: 2 s of plant time go on. The controllers give up on the reference, and the
  // bridge's failsafe holds the pose for 0.5 s (the true tip within 1 cm of where it was), then relaxes
  // it slowly (at most 0.54 cm/s measured by Failsafe.*: within 2 cm over the 2 s).
  constexpr std::uint64_t kOutageCycles = 2000, kHoldCycles = 500;
  ASSERT_TRUE(observer_->wait_for([&] { return observer_->newest_cycle >= kill_cycle + kOutageCycles; }, 120s))
      << "the loop stopped cycling without the supervisor (newest cycle " << observer_->newest_cycle << ")\n"
      << system_->report();
  const auto tip_at_kill = observer_->truth.lower_bound(kill_cycle);
  ASSERT_NE(tip_at_kill, observer_->truth.end());
  double moved_cm = 0, moved_in_hold_cm = 0;
  std::size_t estops = 0;
  for (auto it = tip_at_kill; it != observer_->truth.end(); ++it) {
    moved_cm = std::max(moved_cm, 100.0 * norm3(it->second, tip_at_kill->second));
    if (it->first <= kill_cycle + kHoldCycles) moved_in_hold_cm = moved_cm;
  }
  for (auto it = observer_->torque.lower_bound(kill_cycle); it != observer_->torque.end(); ++it)
    estops += it->second.bridge_mode() == msg::BRIDGE_ESTOP ? 1 : 0;
  const msg::MotorTorqueCmd& held = observer_->torque.rbegin()->second;
  std::printf("[ figures ] supervisor killed at cycle >= %llu; the tip moved at most %.3f cm in %llu cycles, %.3f cm "
              "in %llu; bridge mode %u\n",
              static_cast<unsigned long long>(kill_cycle), moved_in_hold_cm, static_cast<unsigned long long>(kHoldCycles),
              moved_cm, static_cast<unsigned long long>(kOutageCycles), held.bridge_mode());
  EXPECT_LT(moved_in_hold_cm, 1.0);
  EXPECT_LT(moved_cm, 2.0);
  EXPECT_EQ(estops, 0u);
  // The controllers stopped waiting input_timeout_s a cycle for the dead supervisor's reference (the
  // loop ran at 20 cycles a second before).
  for (const char* controller : {"fnitsmc-a", "ann-b"})
    EXPECT_GE(system_->lines_logged(controller, "cdcr/reference silent for"), 1u) << system_->log_tail(controller);

  // The new supervisor, with the same command line: idle, ann-b active as the bridge applies it.
  const std::uint64_t restart_cycle = observer_->newest_cycle;
  const std::size_t decisions_before = observer_->active.size();
  system_->start("supervisor_2", kSupervisorExe, {"serve", "--active", "fnitsmc-a", "--standby", "ann-b"});
  system_->track(shm_);
  wait_idle();
  ASSERT_TRUE(observer_->wait_for(
      [&] { return observer_->in_state(msg::SYSTEM_IDLE) && observer_->status.active_controller_id() == kIdB; }, 30s))
      << "the new supervisor names " << observer_->status.active_controller_id() << " active, not ann-b\n"
      << system_->log_tail("supervisor_2");
  for (std::size_t n = decisions_before; n < observer_->active.size(); ++n)
    EXPECT_EQ(observer_->active[n].active_id(), kIdB) << "a decision for another controller after the restart";

  // A new run from where the robot is, at once (not at a planned cycle): tracked by ann-b, with no
  // switch since the kill.
  ASSERT_TRUE(system_->client({"run", "circle", "--timeout-s", "20"}, 30s, observer_.get()).status.success())
      << system_->report();
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        return observer_->have_status && observer_->status.segment() == msg::SEGMENT_TRACK &&
               observer_->status.trajectory_time_s() >= 0.5;
      },
      kRunBudget))
      << "the new supervisor's run did not reach 0.5 s of its track\n"
      << system_->report();
  std::optional<std::uint64_t> track_start;
  for (auto it = observer_->reference.lower_bound(restart_cycle); it != observer_->reference.end() && !track_start; ++it)
    if (it->second.segment == msg::SEGMENT_TRACK) track_start = it->first;
  ASSERT_TRUE(track_start.has_value()) << "the test saw no track segment of the new run";
  for (auto it = observer_->torque.lower_bound(restart_cycle); it != observer_->torque.end(); ++it) {
    if (it->second.bridge_mode() == msg::BRIDGE_APPLYING) {
      EXPECT_EQ(it->second.source_controller_id(), kIdB) << "cycle " << it->first;
    }
  }
  EXPECT_EQ(observer_->motor_state.rbegin()->second.switches_total(), switches_before);
  const Stats after = stats(observer_->track_errors_cm(), restart_cycle);
  std::printf("[ figures ] the new supervisor's run: tracked from cycle %llu, error mean %.4f peak %.4f cm\n",
              static_cast<unsigned long long>(*track_start), after.mean, after.max);
  EXPECT_LE(after.max, kEventPeakBound_cm);
  expect_torques_sane();

  // The recording, from the first run's start to the second's 0.5 s: every cycle of the services that
  // lived once; of the references, all but one batch (the last the killed supervisor had not sent)
  // before the kill, none while no supervisor ran, and every one of the new supervisor's.
  const std::uint64_t end = observer_->newest_cycle;
  observer_->wait_for([&] { return observer_->newest_cycle > end + 200; }, 30s);   // their batches sent
  ASSERT_TRUE(system_->group().signal(system_->id("recorder"), SIGTERM));
  ASSERT_TRUE(system_->group().wait(system_->id("recorder"), 30s).success()) << system_->log_tail("recorder");
  const recording::Recording rec = recording::read_recording(recording);
  EXPECT_NE(rec.end_summary.find("batch_gaps=0 "), std::string::npos) << rec.end_summary;
  for (const char* topic : {"cdcr/motor_state", "rig/motor_torque_cmd", "sim/ground_truth", "cdcr/tip_state"}) {
    const CycleCoverage c = coverage(cycle_counts(rec.find(topic)), start_cycle_, end);
    std::printf("[ figures ] recording of %s, cycles %llu..%llu: %zu missing, %zu twice\n", topic,
                static_cast<unsigned long long>(start_cycle_), static_cast<unsigned long long>(end), c.missing, c.twice);
    EXPECT_EQ(c.missing, 0u) << topic;
    EXPECT_EQ(c.twice, 0u) << topic;
  }
  const auto references = cycle_counts(rec.find("cdcr/reference"));
  const std::size_t batch_capacity =
      msg::RECORD_BATCH_BYTES / (dds::kRecordEntryHeaderBytes + ((dds::record_sample_bytes<msg::Reference>() + 3) & ~3u));
  std::uint64_t last_before_kill = 0;
  for (std::uint64_t k = start_cycle_; k <= kill_cycle && references.contains(k); ++k) last_before_kill = k;
  std::size_t recorded_after_gap = 0;
  for (std::uint64_t k = last_before_kill + 1; k <= restart_cycle; ++k) recorded_after_gap += references.contains(k);
  // The new supervisor's from its run's first cycle (before, it was joining the lockstep: the loop did
  // not wait for it, and a cycle it was too slow for has no reference).
  std::optional<std::uint64_t> new_run_start;
  for (auto it = observer_->reference.upper_bound(restart_cycle); it != observer_->reference.end() && !new_run_start; ++it)
    if (it->second.trajectory_id != 0) new_run_start = it->first;
  ASSERT_TRUE(new_run_start.has_value()) << "the test saw no reference of the new run";
  const std::size_t new_missing = coverage(references, *new_run_start, end).missing;
  const auto first_new = references.upper_bound(restart_cycle);
  const std::size_t joining_missing =
      first_new == references.end() || first_new->first >= *new_run_start
          ? 0
          : coverage(references, first_new->first, *new_run_start - 1).missing;
  std::printf("[ figures ] recording of cdcr/reference: complete to cycle %llu (the kill seen at %llu; one batch holds "
              "%zu), %zu recorded in the outage; the new run's from %llu, %zu missing (%zu while joining)\n",
              static_cast<unsigned long long>(last_before_kill), static_cast<unsigned long long>(kill_cycle),
              batch_capacity, recorded_after_gap, static_cast<unsigned long long>(*new_run_start), new_missing,
              joining_missing);
  EXPECT_GE(last_before_kill + batch_capacity, kill_cycle) << "more than one batch of references lost";
  EXPECT_EQ(recorded_after_gap, 0u);
  EXPECT_EQ(new_missing, 0u);
}

// (3e) Issue 14: kill -9 of the motor bridge mid-run, and a new one. Nothing commands the motors
// meanwhile; the new bridge takes over the loop without an operator, and the robot is never driven
// outside its contract: no torque beyond the limit, the tip near the reference, and the run goes on
// (or a FAULT names the lost bridge).
TEST_F(MultiProcess, AMotorBridgeRestartTakesOverTheLoopAndTheRobotStaysWithinItsContract) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(53, "lockstep");
  system_->start_default();
  wait_idle();
  run_circle_until(0.5);
  killed_ = true;
  ASSERT_TRUE(system_->group().signal(system_->id("motor_bridge"), SIGKILL));
  ASSERT_FALSE(system_->group().wait(system_->id("motor_bridge"), 10s).running());
  const std::uint64_t killed_ns = monotonic_ns();
  observer_->poll();
  const std::uint64_t kill_cycle = observer_->newest_cycle;
  const auto plant_cycle = [&] { return observer_->truth.empty() ? 0 : observer_->truth.rbegin()->first; };
  // 1 s without a bridge, within lockstep.ack_timeout_s (2 s): the plant waits for it. (Longer, the
  // plant drops it and the supervisor, which steps on motor_state in lockstep, and steps on with the
  // last torque command, as drives without a new setpoint would: the tip drifted up to 6.5 cm in 1 s.)
  observer_->wait_for([] { return false; }, 1s);
  const std::uint64_t outage_plant_cycle = plant_cycle();
  system_->start("motor_bridge_2", kBridgeExe);
  system_->track(shm_);

  // The new bridge's motor_state, 2 s of plant time of it.
  constexpr std::uint64_t kNewCycles = 2000;
  std::uint64_t first_new = 0, newest_new = 0;
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        system_->track(shm_);
        for (auto it = observer_->motor_state.upper_bound(kill_cycle); it != observer_->motor_state.end(); ++it)
          if (it->second.header().stamp_ns() > killed_ns) {
            if (first_new == 0) first_new = it->first;
            newest_new = it->first;
          }
        return first_new != 0 && newest_new >= first_new + kNewCycles;
      },
      120s))
      << "the new bridge did not take over the loop (newest cycle " << newest_new << ")\n"
      << system_->log_tail("motor_bridge_2") << system_->log_tail("plant");
  const std::string event(dds::field_view(observer_->status.last_event()));
  // The first cycle the new bridge applies the active controller.
  std::optional<std::uint64_t> applied;
  for (auto it = observer_->torque.lower_bound(first_new); it != observer_->torque.end() && !applied; ++it)
    if (it->second.bridge_mode() == msg::BRIDGE_APPLYING && it->second.source_controller_id() == kIdA)
      applied = it->first;
  ASSERT_TRUE(applied.has_value()) << "the new bridge never applied fnitsmc-a\n" << system_->log_tail("motor_bridge_2");
  // The tip against the reference from the kill (the outage on the last torque command included).
  const Stats after = stats(observer_->track_errors_cm(), kill_cycle, first_new + kWindow);
  std::printf("[ figures ] bridge killed at cycle >= %llu; the plant at cycle %llu 1 s later; the new bridge's first "
              "cycle %llu, fnitsmc-a applied from %llu; error from the kill to %llu cycles after: mean %.4f peak %.4f cm; "
              "supervisor state %u: %s\n",
              static_cast<unsigned long long>(kill_cycle), static_cast<unsigned long long>(outage_plant_cycle),
              static_cast<unsigned long long>(first_new), static_cast<unsigned long long>(*applied),
              static_cast<unsigned long long>(kWindow), after.mean, after.max, observer_->status.state(), event.c_str());
  // Its first cycles are at pretension while the controllers' commands of them, computed without a
  // motor_state or a reference (the lockstep supervisor steps on motor_state), are not applicable:
  // measured 0-14 cycles; bound 25.
  constexpr std::uint64_t kNewBridgeTakeoverCycles = 25;
  EXPECT_LE(*applied - first_new, kNewBridgeTakeoverCycles);
  EXPECT_LE(first_new, kill_cycle + kNewBridgeTakeoverCycles) << "the plant did not wait for the bridge";
  EXPECT_LE(after.max, kEventPeakBound_cm);
  // Within fault.after_lost_s (5 s) the run goes on; a FAULT would have to name the bridge.
  if (observer_->in_state(msg::SYSTEM_FAULT)) {
    EXPECT_NE(event.find("motor bridge"), std::string::npos) << event;
  } else {
    EXPECT_TRUE(observer_->in_state(msg::SYSTEM_RUNNING) || observer_->in_state(msg::SYSTEM_HOLD)) << event;
  }
  expect_torques_sane();
  for (const auto& [k, p] : observer_->truth)
    ASSERT_TRUE(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2])) << "cycle " << k;
}

// (4) Rogue writers: NaN / out-of-range cable commands are rejected, a second reference writer is dropped,
// the rejections counted in the status and the drops logged, and the robot does not notice.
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

  // In the active controller's partition (without DDS Security anyone may write there): a stranger's
  // id is refused as not the partition's, the active id's bad tensions by the bridge's checks.
  dds::Writer<msg::CableCmd> rogue_cmd(observer_->participant(), dds::topics::kCableCmd,
                                       dds::controller_partition("fnitsmc-a"));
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
  // The cable commands reach the bridge's checks (cdcr/cable_cmd has a writer per controller); the
  // references are a second writer's on the one-writer cdcr/reference and are dropped by every
  // controller's reader before its range check (that check: ControllerCycle.RogueReferencesAreRejectedAndCounted).
  ASSERT_TRUE(observer_->wait_for(
      [&] { return observer_->status.bridge_commands_rejected_total() > rejected_before; }, 30s))
      << "system_status: bridge_commands_rejected_total " << observer_->status.bridge_commands_rejected_total()
      << " (before " << rejected_before << ")\n"
      << system_->log_tail("motor_bridge");
  for (const char* controller : {"fnitsmc-a", "ann-b"}) {
    EXPECT_GT(system_->foreign_drops_logged(controller, "cdcr/reference"), 0u)
        << controller << " did not drop the rogue's references\n"
        << system_->log_tail(controller);
  }
  const auto& ms1 = observer_->motor_state.rbegin()->second;
  std::printf("[ figures ] %d rogue cable commands and references: bridge rejected %llu, ignored %llu; controllers "
              "rejected %llu inputs; fnitsmc-a logged %zu drops of a second reference writer\n",
              written, static_cast<unsigned long long>(ms1.commands_rejected_total() - rejected_before),
              static_cast<unsigned long long>(ms1.commands_ignored_total() - ignored_before),
              static_cast<unsigned long long>(observer_->status.controller_inputs_rejected_total() -
                                              inputs_rejected_before),
              system_->foreign_drops_logged("fnitsmc-a", "cdcr/reference"));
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

// (5) With no arguments (only the domain from the environment) every service starts; in wall-clock
// mode the loop runs at 1 kHz and tracks the circle; SIGTERM stops each one with exit code 0
// (TearDown checks that, no leftover process and no leftover shared memory).
//
// What is asserted about speed, and why it is robust on a shared 2-core machine: the mean control
// period over the whole run, from the plant's own stamps (rig samples' origin_stamp_ns, carried by
// motor_state) divided by the cycle numbers, lies within [0.8, 1.25] ms. The plant steps on an
// absolute 1 ms timer, so a late wake-up is caught up on the next tick and costs nothing; only a
// plant descheduled for more than a whole period loses time, and reaching 1.25 ms would take 2.75 s
// lost over an 11 s run. The test receiving samples late or missing some does not matter (stamps,
// not arrival times). Tracking is printed, not asserted: in wall mode a command that misses its 1 ms
// slot is applied one cycle late, which depends on the load (the lockstep tests assert tracking).
TEST_F(MultiProcess, WallClockDefaultsRunAt1kHzTrackTheCircleAndStopCleanly) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(45, "wall");
  system_->start_default(/*by_hand=*/true);
  ASSERT_TRUE(observer_->wait_for([&] { return observer_->in_state(msg::SYSTEM_IDLE) && observer_->newest_cycle > 0; },
                                  60s))
      << system_->report();
  system_->track(shm_);
  run_circle_until(0.0, /*fault_ends_wait=*/true);
  if (HasFatalFailure()) return;
  if (observer_->in_state(msg::SYSTEM_FAULT)) {
    // An overloaded machine can starve the chain during the approach already: the contract's outcome
    // then is the bridge's failsafe and the supervisor's fault, not a pose the robot cannot survive.
    const std::string event(dds::field_view(observer_->status.last_event()));
    std::printf("[ note    ] wall clock: the system faulted before tracking (%s): the chain missed its 1 ms "
                "slot; rate and tracking not asserted\n", event.c_str());
    RecordProperty("wall_tracking", "not asserted: faulted before tracking (overload)");
    // The fault's event (the failsafe, or the supervisor's starvation rule), or a fallback the bridge
    // reported after it.
    EXPECT_TRUE(event.find("failsafe") != std::string::npos || event.find("fell back") != std::string::npos ||
                event.find("the loop is starved") != std::string::npos)
        << event;
    expect_torques_sane();
    return;
  }
  const std::uint32_t active = observer_->status.active_controller_id();
  const std::uint64_t fallbacks_before = observer_->motor_state.rbegin()->second.fallbacks_total();
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        return observer_->in_state(msg::SYSTEM_HOLD) || observer_->in_state(msg::SYSTEM_FAULT) ||
               observer_->in_state(msg::SYSTEM_ESTOP);
      },
      kRunBudget))
      << system_->report();
  observer_->poll();
  system_->track(shm_);

  const auto range = observer_->track_cycles();
  ASSERT_TRUE(range.has_value());
  // First and last motor_state of the run the test holds (approach start to the hold).
  std::optional<std::uint64_t> run_first;
  for (const auto& [k, ref] : observer_->reference) {
    if (ref.segment == msg::SEGMENT_APPROACH) {
      run_first = k;
      break;
    }
  }
  ASSERT_TRUE(run_first.has_value());
  const auto first_ms = observer_->motor_state.lower_bound(*run_first);
  const auto last_ms = std::prev(observer_->motor_state.end());
  ASSERT_TRUE(first_ms != observer_->motor_state.end() && last_ms->first > first_ms->first + 1000);
  const double cycles = static_cast<double>(last_ms->first - first_ms->first);
  const double mean_period_ms =
      1e-6 * static_cast<double>(last_ms->second.header().origin_stamp_ns() - first_ms->second.header().origin_stamp_ns()) /
      cycles;
  // The longest gap between consecutive cycles the test holds (information: shows stalls).
  double longest_gap_ms = 0;
  for (auto it = std::next(first_ms); it != observer_->motor_state.end(); ++it) {
    const auto prev = std::prev(it);
    if (it->first != prev->first + 1) continue;
    longest_gap_ms = std::max(
        longest_gap_ms,
        1e-6 * static_cast<double>(it->second.header().origin_stamp_ns() - prev->second.header().origin_stamp_ns()));
  }
  const Stats e = stats(observer_->track_errors_cm());
  const auto& ms_last = last_ms->second;
  std::printf("[ figures ] wall clock: %.0f cycles (%llu..%llu), mean period %.4f ms (%.1f Hz), longest period %.3f ms; "
              "cycles without command at the bridge %llu\n",
              cycles, static_cast<unsigned long long>(first_ms->first), static_cast<unsigned long long>(last_ms->first),
              mean_period_ms, 1e3 / mean_period_ms, longest_gap_ms,
              static_cast<unsigned long long>(ms_last.cycles_without_command_total()));
  std::printf("[ figures ] wall clock circle, active %s: mean %.4f cm, peak %.4f cm over %zu cycles\n",
              active == kIdA ? "fnitsmc-a" : active == kIdB ? "ann-b" : "?", e.mean, e.max, e.n);
  EXPECT_GE(mean_period_ms, 0.8);
  EXPECT_LE(mean_period_ms, 1.25);
  std::size_t valid = 0;
  for (const auto& [k, flags] : observer_->tip_flags) valid += (flags & msg::TIP_VALID) != 0 ? 1 : 0;
  EXPECT_GT(valid, 0u) << "no valid tip_state";
  expect_torques_sane();
  ASSERT_TRUE(active == kIdA || active == kIdB) << "active controller " << active;
  // Tracking needs the chain (bridge -> controllers -> bridge) to fit in the 1 ms slot. When it
  // does not, the contract says what happens: the bridge falls back (3 cycles without the applied
  // controller's command), and without a live controller it enters failsafe and the supervisor
  // faults. Those are the bridge's counters and mode, not a guess: then the tracking is not asserted
  // (the figures are printed; the rate above still is). Measured on the shared machine at a load
  // average of 7-8: 113 fallbacks, the plant missing the cycle's torque in 90 % of the cycles, a fault.
  const std::uint64_t fallbacks = ms_last.fallbacks_total() - fallbacks_before;
  // The same overload with both controllers late shows as failsafe instead (the bridge's mode in the
  // run's motor_state), and the supervisor faults once it lasts failsafe.hold_s. A few failsafe cycles
  // happen in good runs too (153 in one here, tracked at 1.85 cm): only the fault counts.
  std::uint64_t failsafe_cycles = 0;
  for (auto it = first_ms; it != observer_->motor_state.end(); ++it)
    failsafe_cycles += it->second.bridge_mode() == msg::BRIDGE_FAILSAFE_HOLD ||
                       it->second.bridge_mode() == msg::BRIDGE_FAILSAFE_RAMP;
  std::printf("[ figures ] wall clock: %llu fallbacks, %llu failsafe cycles during the run, final state %u\n",
              static_cast<unsigned long long>(fallbacks), static_cast<unsigned long long>(failsafe_cycles),
              observer_->status.state());
  const bool failsafe_fault = failsafe_cycles > 0 && observer_->in_state(msg::SYSTEM_FAULT);
  // More than supervisor.fault.starved_fraction of a second's cycles without a command: the
  // supervisor stops the run, naming it (the contract's safe stop on a host that cannot keep up).
  const bool starved_fault = observer_->in_state(msg::SYSTEM_FAULT) &&
                             std::string(dds::field_view(observer_->status.last_event())).find("the loop is starved") !=
                                 std::string::npos;
  if (fallbacks > 0 || failsafe_fault || starved_fault) {
    RecordProperty("wall_tracking",
                   "not asserted: the machine could not run the chain at 1 kHz (fallbacks, a failsafe or starvation fault)");
    std::printf("[ note    ] wall clock: the chain missed its 1 ms slot (%llu fallbacks, %llu failsafe cycles%s), "
                "tracking not asserted\n",
                static_cast<unsigned long long>(fallbacks), static_cast<unsigned long long>(failsafe_cycles),
                starved_fault ? ", the supervisor faulted: the loop is starved" : "");
    expect_torques_sane();
    return;
  }
  EXPECT_TRUE(observer_->in_state(msg::SYSTEM_HOLD)) << dds::field_view(observer_->status.last_event());
  EXPECT_GE(static_cast<double>(e.n), 0.5 * static_cast<double>(range->second - range->first + 1));
#ifdef CDCR_HAVE_STUDY
  const std::string algorithm = active == kIdA ? "fnitsmc" : "ann-fnitsmc";
  study::ClosedLoopStudy offline(study::load_study_config());
  const auto result = offline.run(study::RunSpec{algorithm, "circle", true, study::Feedback::kEstimate, 1e-3}, false);
  // A wall-clock run's tracking depends on the machine's load (a command that misses its slot is
  // applied a cycle late): this test asserts the loop's contract above, and only prints the figure.
  std::printf("[ figures ] offline %s circle water estimate 1 kHz: mean %.4f cm; wall/offline mean %.3f\n",
              algorithm.c_str(), result.metrics.mean_abs_error_cm, e.mean / result.metrics.mean_abs_error_cm);
#endif
}

// (6) Lockstep runs are deterministic: the same launch (deploy/launch/lockstep_determinism.yaml: every
// controller a member from cycle 1, run at a named cycle, switch at a named trajectory time) twice,
// one after the other on two domains (at the same time, 14 participants starting together on 2 loaded
// cores once left a controller unmatched for 20 s), gives bit-identical
// figures in cdcr-sim --recording --json: mean/peak/RMS error per segment, switch cycle, command jump,
// counters. Not compared: the deadline misses (wall-time QoS deadlines) and the recorder's summary.
TEST_F(MultiProcess, LockstepRunsAreDeterministic) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe, kRecorderExe, kSimExe,
                   kLaunchExe);
  const fs::path logs = fs::path(CDCR_MP_LOG_DIR) / "LockstepRunsAreDeterministic";
  std::error_code ec;
  fs::remove_all(logs, ec);
  fs::create_directories(logs);
  const std::set<std::string> exes{kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe, kRecorderExe};
  // Started from a folder outside the tree: the launch file's paths resolve against its own folder.
  const ScopedCwd cwd(logs);
  constexpr std::array<std::uint32_t, 2> kDomains{50, 51};
  ProcessGroup group;
  std::array<nlohmann::json, 2> summary;
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string run = "run" + std::to_string(i + 1);
    const ProcessGroup::Id launch_id = group.start(ProcessSpec{
        "cdcr-launch " + run,
        {kLaunchExe, (fs::path(CDCR_SOURCE_DIR) / "deploy/launch/lockstep_determinism.yaml").string(), "--domain",
         std::to_string(kDomains[i]), "--qos", CDCR_QOS_FILE, "--log-dir", (logs / run).string()},
        {},
        logs / (run + "-launcher.log")});
    const ExitStatus st = group.wait(launch_id, kRunBudget);
    std::string log;
    for (const auto& line : launch::tail_lines(logs / (run + "-launcher.log"), 60)) log += "  | " + line + "\n";
    ASSERT_TRUE(st.success()) << run << ": " << st.describe() << "\n" << log;
    std::printf("[ %s ]\n%s", run.c_str(), log.c_str());
    std::ifstream in(logs / run / "summary.json");
    ASSERT_TRUE(in.good()) << "no " << (logs / run / "summary.json");
    summary[i] = nlohmann::json::parse(in);
    EXPECT_TRUE(leftover_processes(exes, kDomains[i]).empty());
  }
  std::size_t compared = 0;
  // Not controller_inputs_rejected: a count over the whole run, idle start-up included, where a
  // controller can give up on tip_state(1) when the estimator's first sample raced its match (seen
  // once in 4 pairs of runs: 1 vs 0, every tracking figure identical); printed below.
  for (const char* key : {"track_cycles", "track", "segments", "switches", "cycles_without_command", "cycles_missing",
                          "commands_rejected", "fallbacks"}) {
    ASSERT_TRUE(summary[0].contains(key)) << key;
    EXPECT_EQ(summary[0][key].dump(), summary[1][key].dump()) << key << " differs";
    ++compared;
  }
  std::printf("[ figures ] determinism: %zu keys compared; run 1: track %s; switches %s\n", compared,
              summary[0]["track"].dump().c_str(), summary[0]["switches"].dump().c_str());
  std::printf("[ figures ] not compared: controller inputs rejected %s / %s; (wall time) deadline misses %s / %s; "
              "recorder %s / %s\n",
              summary[0]["controller_inputs_rejected"].dump().c_str(), summary[1]["controller_inputs_rejected"].dump().c_str(),
              summary[0]["deadline_misses"].dump().c_str(), summary[1]["deadline_misses"].dump().c_str(),
              summary[0]["recorder"].dump().c_str(), summary[1]["recorder"].dump().c_str());
  // A run that tracks nothing would compare equal too.
  EXPECT_GT(summary[0]["track_cycles"].get<std::uint64_t>(), 900u);
  ASSERT_EQ(summary[0]["switches"].size(), 1u) << summary[0]["switches"].dump();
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
  // Started from a folder outside the tree, as a user may: the launch file's paths resolve against its
  // own folder ({launch_dir}).
  fs::create_directories(logs);
  const ScopedCwd cwd(logs);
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

  // The recording it left: MCAP, read completely by the format's reference reader with the recorder's
  // own counts; its text export reads back to the same table (the rows of each format against the
  // samples themselves: Recorder.AnMcapRecordingHoldsTheSameRowsAndTheIdlAsItsSchemas).
  const fs::path mcap = logs / "recording.mcap";
  const nlohmann::json seen = test_support::mcap_reference_reader(mcap);
  ASSERT_FALSE(seen.is_null());
  // Every message as Foxglove decodes it (the omgidl schema) and as a ROS 2 tool would (cdcr_msgs):
  // the same fields.
  const nlohmann::json decoded = test_support::mcap_decode_check(mcap);
  ASSERT_FALSE(decoded.is_null());
  EXPECT_TRUE(decoded["problems"].empty()) << decoded["problems"].dump();
  EXPECT_EQ(decoded["counts"], seen["counts"]);
  const recording::Recording rec = recording::read_recording(mcap);
  std::map<std::string, std::uint64_t> recorder_counts;   // the recorder's end summary: "topic=n"
  std::uint64_t recorder_samples = 0;
  {
    std::istringstream words(rec.end_summary);
    for (std::string w; words >> w;) {
      const std::size_t eq = w.find('=');
      if (eq == std::string::npos) continue;
      if (w.substr(0, eq) == "samples") recorder_samples = std::stoull(w.substr(eq + 1));
      if (w.find('/') < eq) recorder_counts[w.substr(0, eq)] = std::stoull(w.substr(eq + 1));
    }
  }
  ASSERT_GT(recorder_samples, 0u) << "no end summary in the recording: " << rec.end_summary;
  EXPECT_EQ(seen["messages"].get<std::uint64_t>(), recorder_samples);
  EXPECT_EQ(seen["indexedMessages"].get<std::uint64_t>(), recorder_samples);
  EXPECT_EQ(seen["statisticsMessageCount"].get<std::uint64_t>(), recorder_samples);
  for (const std::string_view topic : recording::kRecordedTopics) {
    const std::string t(topic);
    ASSERT_TRUE(recorder_counts.contains(t)) << t << " is not in the recorder's summary: " << rec.end_summary;
    EXPECT_EQ(seen["counts"][t].get<std::uint64_t>(), recorder_counts[t]) << t;
    EXPECT_EQ(seen["indexedCounts"][t].get<std::uint64_t>(), recorder_counts[t]) << t;
    ASSERT_NE(rec.find(t), nullptr) << t;
    EXPECT_EQ(rec.find(t)->rows(), recorder_counts[t]) << t;
  }
  EXPECT_EQ(seen["channels"].size(), std::size(recording::kRecordedTopics));
  for (const auto& c : seen["channels"]) EXPECT_EQ(c["encoding"], "cdr") << c;
  for (const auto& schema : seen["schemas"]) {
    EXPECT_EQ(schema["encoding"], "omgidl") << schema;
    EXPECT_GT(schema["bytes"].get<std::size_t>(), 0u) << schema;
  }

  const fs::path text = logs / "recording.txt";
  const auto sim = [&](std::vector<std::string> args) {
    args.insert(args.begin(), kSimExe);
    args.insert(args.end(), {"--log-level", "off"});
    const CommandResult c = launch::run_command(ProcessSpec{"cdcr-sim", args, {}, {}}, 120s);
    EXPECT_TRUE(c.status.success()) << c.status.describe() << "\n" << c.output;
    return c.output;
  };
  sim({"--recording", mcap.string(), "--export-text", text.string()});
  const std::string from_mcap = sim({"--recording", mcap.string()});
  EXPECT_NE(from_mcap.find("switch at cycle"), std::string::npos) << from_mcap;
  EXPECT_EQ(sim({"--recording", text.string()}), from_mcap);
  // Its figures: titled with the feedback the run really used, the switch marked where it happened.
  sim({"--recording", mcap.string(), "--out", (logs / "figures").string()});
  std::ifstream gp_file(logs / "figures" / "recorded_run.gp");
  const std::string gp((std::istreambuf_iterator<char>(gp_file)), std::istreambuf_iterator<char>());
  EXPECT_NE(gp.find("recorded run, collocated feedback"), std::string::npos) << gp.substr(0, 2000);
  EXPECT_NE(gp.find("set label 'switch fnitsmc-a -> ann-b' at 2.5"), std::string::npos) << gp.substr(0, 2000);
  for (const char* png : {"recorded_run_path.png", "recorded_run_error.png", "recorded_run_control.png"})
    EXPECT_GT(fs::file_size(logs / "figures" / png), 10'000u) << png;
  const double factor = static_cast<double>(fs::file_size(text)) / static_cast<double>(fs::file_size(mcap));
  std::printf("[ figures ] recording: MCAP %.1f MB, the text format of the same samples %.1f MB (%.2f x)\n",
              static_cast<double>(fs::file_size(mcap)) / 1e6, static_cast<double>(fs::file_size(text)) / 1e6, factor);
  EXPECT_GE(factor, kMcapSmallerFactor);
}

// (3c) Replace a controller process while plant, bridge, estimator and supervisor keep running: stop
// the shadow ann-b, start a PID under a new name (another algorithm, a new process), switch to it.
TEST_F(MultiProcess, AControllerProcessIsReplacedAndSwitchedToWhileTheRestKeepsRunning) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(49, "lockstep");
  system_->start_default();
  wait_idle();
  run_circle_until(0.2);
  if (HasFatalFailure()) return;
  std::map<std::string, pid_t> rest;
  for (const char* name : {"plant", "motor_bridge", "imu_estimator", "supervisor", "fnitsmc-a"})
    rest[name] = system_->group().pid(system_->id(name));

  const ExitStatus stopped = system_->group().stop(system_->id("ann-b"));
  EXPECT_TRUE(stopped.success()) << "ann-b: " << stopped.describe();
  system_->start("pid-c", kControllerExe, {"--id", "pid-c", "--algorithm", "pid"});
  const std::uint32_t id_c = dds::controller_id_of("pid-c");
  // The newcomer computes in shadow before it is switched to.
  ASSERT_TRUE(observer_->wait_for([&] { return observer_->cable_cmd[id_c].size() > 50; }, 60s))
      << "pid-c never published\n" << system_->report();
  const std::uint64_t before = observer_->newest_cycle;
  ASSERT_TRUE(system_->client({"switch", "pid-c", "--timeout-s", "20", "--switch-wait-s", "120"}, 150s,
                              observer_.get()).status.success())
      << system_->report();
  std::optional<std::uint64_t> switch_cycle;
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        for (auto it = observer_->torque.upper_bound(before); it != observer_->torque.end(); ++it)
          if (it->second.source_controller_id() == id_c) {
            switch_cycle = it->first;
            return true;
          }
        return false;
      },
      60s))
      << "the bridge never applied pid-c\n" << system_->report();
  observer_->wait_for([&] { return observer_->newest_cycle > *switch_cycle + kWindow; }, kRunBudget);
  // Every cycle around the replacement and the switch had a controller's command.
  const auto check = check_commands(before, *switch_cycle + kWindow);
  EXPECT_TRUE(check.not_from_controller.empty()) << check.not_from_controller.size() << " cycles without a command";
  EXPECT_EQ(motor_state_at(*switch_cycle + kWindow).cycles_without_command_total(),
            motor_state_at(before).cycles_without_command_total());
  for (const auto& [name, pid] : rest) {
    EXPECT_TRUE(system_->group().running(system_->id(name))) << name << " stopped";
    EXPECT_EQ(system_->group().pid(system_->id(name)), pid) << name << " was restarted";
  }
  const Stats after = stats(observer_->track_errors_cm(), *switch_cycle, *switch_cycle + kWindow);
  std::printf("[ figures ] replaced ann-b by pid-c, applied from cycle %llu; peak error after %.4f cm\n",
              static_cast<unsigned long long>(*switch_cycle), after.max);
  EXPECT_LE(after.max, kEventPeakBound_cm);
  wait_hold();
  expect_torques_sane();
}

// (3d) With no live controller the bridge's failsafe holds the robot: hold the last tensions, then ramp
// to the pretension; the supervisor goes to fault; torques stay within the limit.
TEST_F(MultiProcess, WithNoLiveControllerTheBridgeFailsafeHoldsThenRamps) {
  REQUIRE_SERVICES(kPlantExe, kBridgeExe, kEstimatorExe, kControllerExe, kSupervisorExe);
  start_system(50, "lockstep");
  system_->start_default();
  wait_idle();
  run_circle_until(0.5);
  if (HasFatalFailure()) return;
  system_->track(shm_);
  killed_ = true;
  const std::uint64_t kill_cycle = observer_->newest_cycle;
  for (const char* name : {"fnitsmc-a", "ann-b"}) ASSERT_TRUE(system_->group().signal(system_->id(name), SIGKILL));
  for (const char* name : {"fnitsmc-a", "ann-b"}) system_->group().wait(system_->id(name), 10s);
  // Hold first, then the ramp to pretension (failsafe.hold_s = 0.5 s of plant time).
  std::optional<std::uint64_t> hold_cycle, ramp_cycle;
  ASSERT_TRUE(observer_->wait_for(
      [&] {
        for (auto it = observer_->torque.upper_bound(kill_cycle); it != observer_->torque.end(); ++it) {
          if (!hold_cycle && it->second.bridge_mode() == msg::BRIDGE_FAILSAFE_HOLD) hold_cycle = it->first;
          if (!ramp_cycle && it->second.bridge_mode() == msg::BRIDGE_FAILSAFE_RAMP) ramp_cycle = it->first;
        }
        return hold_cycle && ramp_cycle;
      },
      kRunBudget))
      << "the bridge did not hold then ramp\n" << system_->log_tail("motor_bridge") << system_->report();
  std::printf("[ figures ] both controllers killed at cycle >= %llu: hold from %llu, ramp from %llu\n",
              static_cast<unsigned long long>(kill_cycle), static_cast<unsigned long long>(*hold_cycle),
              static_cast<unsigned long long>(*ramp_cycle));
  EXPECT_LT(*hold_cycle, *ramp_cycle);
  // The hold lasts failsafe.hold_s = 0.5 s of plant time (500 cycles), give or take the detection.
  EXPECT_GE(*ramp_cycle - *hold_cycle, 450u);
  EXPECT_LE(*ramp_cycle - *hold_cycle, 600u);
  EXPECT_TRUE(observer_->wait_for([&] { return observer_->in_state(msg::SYSTEM_FAULT); }, 60s))
      << "the supervisor did not go to fault\n" << system_->log_tail("supervisor");
  // Without a controller the bridge stopped waiting input_timeout_s a cycle for their commands (the
  // hold's 500 cycles took 25 s of wall time before).
  EXPECT_GE(system_->lines_logged("motor_bridge", "the controllers are silent"), 1u) << system_->log_tail("motor_bridge");
  expect_torques_sane();
}

}  // namespace
}  // namespace cdcr::multiprocess
