// BridgeLogic without DDS: switch, late handover, fallback, failsafe, e-stop, rejection, and a
// randomised garbage test that the torque is always finite and within the limit.
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "motor_bridge/bridge_logic.hpp"

namespace cdcr::bridge {
namespace {

constexpr std::uint32_t kA = 0x80000011u;
constexpr std::uint32_t kB = 0x80000022u;
constexpr std::uint32_t kRogue = 0x80000033u;
constexpr double kPeriod = 1e-3;
constexpr std::uint32_t kRoleShadow = 1;

CableCommand command(std::uint32_t id, std::uint64_t k, double tension, std::uint32_t role = kRoleActive,
                     std::uint32_t status = kUpdateOk) {
  CableCommand c;
  c.controller_id = id;
  c.cycle = k;
  c.role = role;
  c.update_status = status;
  c.tension_N = {tension, tension + 1.0, tension + 2.0, tension + 3.0};
  c.task_force_N = {tension / 10.0, 0.0, -1.0};
  return c;
}

double time_of(std::uint64_t k) { return static_cast<double>(k - 1) * kPeriod; }

double expected_torque(const BridgeParams& p, double tension) {
  return tension * p.spool_radius_m / p.motor_efficiency;
}

/// A bridge with A active, B standby from cycle 1, and cycles 1..n applied from A.
class BridgeLogicTest : public ::testing::Test {
 protected:
  BridgeLogicTest() : logic(params) {}
  void start_with_a(std::uint64_t cycles) {
    logic.set_decision({kA, kB, 1, false});
    for (std::uint64_t k = 1; k <= cycles; ++k) {
      ASSERT_EQ(logic.offer(command(kA, k, 10.0 + k)), Offer::kStored);
      ASSERT_EQ(logic.offer(command(kB, k, 50.0 + k, kRoleShadow)), Offer::kStored);
      ASSERT_TRUE(logic.ready(k));
      logic.complete(k, time_of(k));
    }
  }
  /// Exact cycle semantics (lockstep): command_max_age_cycles = 0; its wall-clock use has its own test.
  static BridgeParams exact() {
    BridgeParams p;
    p.command_max_age_cycles = 0;
    p.max_tension_step_N = 0.0;   // the tests' tensions jump; the step limit has a test of its own
    p.max_tension_spread_N = 0.0;   // ... and spread: so has the spread limit
    return p;
  }
  BridgeParams params = exact();
  BridgeLogic logic{params};
};

// Issue 14: a cable_cmd 50 cycles ahead under the active id was kept as that controller's newest
// command; every real command of the cycles before it was dropped as older, the bridge held, and at
// the forged cycle the forged tension was applied. One slot per (controller, cycle) keeps them apart.
TEST_F(BridgeLogicTest, ACommandForALaterCycleDisplacesNoneOfTheCyclesBeforeIt) {
  start_with_a(10);
  ASSERT_EQ(logic.offer(command(kA, 60, 300.0)), Offer::kStored);   // forged, 50 ahead
  for (std::uint64_t k = 11; k < 60; ++k) {
    ASSERT_EQ(logic.offer(command(kA, k, 10.0 + k)), Offer::kStored) << k;
    ASSERT_EQ(logic.offer(command(kB, k, 50.0 + k, kRoleShadow)), Offer::kStored) << k;
    ASSERT_TRUE(logic.ready(k)) << k;
    const CycleOutput& out = logic.complete(k, time_of(k));
    ASSERT_EQ(out.mode, Mode::kApplying) << k;
    ASSERT_DOUBLE_EQ(out.tension_N[0], 10.0 + k) << k;
  }
  // The real command of the forged cycle, arriving after it, replaces it.
  ASSERT_EQ(logic.offer(command(kA, 60, 70.0)), Offer::kStored);
  ASSERT_TRUE(logic.ready(60));
  EXPECT_DOUBLE_EQ(logic.complete(60, time_of(60)).tension_N[0], 70.0);
  EXPECT_EQ(logic.counters().fallbacks_total, 0u);
  EXPECT_EQ(logic.counters().cycles_without_command_total, 0u);
}

// A flood of commands ahead fills every slot: the nearest cycles are still kept, the farthest dropped
// and counted.
TEST_F(BridgeLogicTest, AFloodOfCommandsAheadKeepsTheNearestCycles) {
  start_with_a(10);
  for (std::uint64_t k = 100; k < 100 + 3 * BridgeLogic::kSlots; ++k) logic.offer(command(kA, k, 300.0));
  EXPECT_GT(logic.counters().commands_dropped_full_total, 0u);
  for (std::uint64_t k = 11; k <= 40; ++k) {
    logic.offer(command(kA, k, 10.0 + k));
    logic.offer(command(kB, k, 50.0 + k, kRoleShadow));
    ASSERT_TRUE(logic.ready(k)) << k;
    ASSERT_DOUBLE_EQ(logic.complete(k, time_of(k)).tension_N[0], 10.0 + k) << k;
  }
  EXPECT_EQ(logic.counters().fallbacks_total, 0u);
}

// Wall clock: a command at most command_max_age_cycles old stands in for a missing one (no fallback
// from a late chain), but a silent controller still falls back once its newest command is too old.
TEST_F(BridgeLogicTest, WallClockAppliesARecentCommandThenFallsBackWhenItIsTooOld) {
  BridgeParams wall;   // the default: command_max_age_cycles = 2
  ASSERT_EQ(wall.command_max_age_cycles, 2);
  BridgeLogic bridge(wall);
  bridge.set_decision({kA, kB, 1, false});
  bridge.offer(command(kA, 1, 20.0));
  ASSERT_EQ(bridge.complete(1, time_of(1)).source_controller_id, kA);
  // A's command of cycle 2 arrives only after cycle 2 was given up: it still stands in for cycle 3.
  EXPECT_EQ(bridge.complete(2, time_of(2)).mode, Mode::kApplying);   // cycle 1's command, 1 old
  bridge.offer(command(kA, 2, 22.0));
  const CycleOutput& three = bridge.complete(3, time_of(3));
  EXPECT_EQ(three.mode, Mode::kApplying);
  EXPECT_DOUBLE_EQ(three.tension_N[0], 22.0);
  EXPECT_EQ(bridge.counters().fallbacks_total, 0u);
  EXPECT_EQ(bridge.counters().stale_applied_total, 2u);
  // Then A is silent: cycles 4 (2 old) applied, 5.. missing; fallback after fallback_after_cycles more.
  std::uint64_t k = 4;
  EXPECT_EQ(bridge.complete(k, time_of(k)).mode, Mode::kApplying);
  for (int missing = 1; missing <= wall.fallback_after_cycles; ++missing) {
    ++k;
    bridge.offer(command(kB, k, 50.0, kRoleShadow));
    const CycleOutput& out = bridge.complete(k, time_of(k));
    EXPECT_EQ(out.fell_back, missing == wall.fallback_after_cycles) << k;
  }
  EXPECT_EQ(bridge.counters().fallbacks_total, 1u);
}

TEST_F(BridgeLogicTest, StartsAtPretensionAndConvertsTensionToTorque) {
  EXPECT_EQ(logic.last().mode, Mode::kFailsafePretension);
  const CycleOutput& idle = logic.complete(1, 0.0);   // no decision, no commands: nothing to wait for
  EXPECT_EQ(idle.mode, Mode::kFailsafePretension);
  for (int c = 0; c < kCables; ++c) EXPECT_DOUBLE_EQ(idle.torque_Nm[c], expected_torque(params, params.pretension_N));
  EXPECT_EQ(logic.counters().cycles_without_command_total, 0u);

  logic.set_decision({kA, kB, 2, false});
  EXPECT_FALSE(logic.ready(2));   // the named controller's command is not in yet
  logic.offer(command(kA, 2, 100.0));
  EXPECT_TRUE(logic.ready(2));
  const CycleOutput& out = logic.complete(2, time_of(2));
  EXPECT_EQ(out.mode, Mode::kApplying);
  EXPECT_EQ(out.applied_controller_id, kA);
  EXPECT_EQ(out.source_controller_id, kA);
  EXPECT_EQ(out.applied_cycle, 2u);
  for (int c = 0; c < kCables; ++c) EXPECT_DOUBLE_EQ(out.torque_Nm[c], expected_torque(params, 100.0 + c));
  EXPECT_DOUBLE_EQ(out.task_force_N[0], 10.0);
  EXPECT_EQ(logic.counters().switches_total, 0u) << "the first activation is not a switch";
  EXPECT_EQ(logic.counters().commands_applied_total, 1u);
}

TEST_F(BridgeLogicTest, SwitchesAtTheEffectiveCycleWithoutACycleWithoutCommand) {
  start_with_a(10);
  constexpr std::uint64_t kE = 15;
  logic.set_decision({kB, kA, kE, false});
  for (std::uint64_t k = 11; k <= 20; ++k) {
    // Each controller says ROLE_ACTIVE exactly when the decision makes it active (docs/services.md).
    logic.offer(command(kA, k, 10.0 + k, k < kE ? kRoleActive : kRoleShadow));
    logic.offer(command(kB, k, 50.0 + k, k >= kE ? kRoleActive : kRoleShadow));
    ASSERT_TRUE(logic.ready(k));
    const CycleOutput& out = logic.complete(k, time_of(k));
    ASSERT_EQ(out.mode, Mode::kApplying) << k;
    const std::uint32_t expected = k < kE ? kA : kB;
    EXPECT_EQ(out.applied_controller_id, expected) << k;
    EXPECT_DOUBLE_EQ(out.tension_N[0], (k < kE ? 10.0 : 50.0) + k) << k;
    EXPECT_EQ(out.switched, k == kE) << k;
  }
  EXPECT_EQ(logic.counters().switches_total, 1u);
  EXPECT_EQ(logic.counters().cycles_without_command_total, 0u);
  EXPECT_EQ(logic.counters().late_handovers_total, 0u);
  EXPECT_EQ(logic.counters().commands_ignored_total, 0u);
}

TEST_F(BridgeLogicTest, LateHandoverKeepsTheOldControllerUntilTheNewOneSaysActive) {
  start_with_a(10);
  logic.set_decision({kB, kA, 12, false});
  const std::uint64_t b_active_from = 15;   // B is three cycles late
  for (std::uint64_t k = 11; k <= 17; ++k) {
    logic.offer(command(kA, k, 10.0 + k, k < 12 ? kRoleActive : kRoleShadow));
    logic.offer(command(kB, k, 50.0 + k, k >= b_active_from ? kRoleActive : kRoleShadow));
    ASSERT_TRUE(logic.ready(k));
    const CycleOutput& out = logic.complete(k, time_of(k));
    EXPECT_EQ(out.applied_controller_id, k < b_active_from ? kA : kB) << k;
    EXPECT_EQ(out.mode, Mode::kApplying);
  }
  EXPECT_EQ(logic.counters().late_handovers_total, b_active_from - 12);
  EXPECT_EQ(logic.counters().switches_total, 1u);
  EXPECT_EQ(logic.counters().cycles_without_command_total, 0u);
}

TEST_F(BridgeLogicTest, SwitchWaitsForTheNewControllersCommandBeforeItIsReady) {
  start_with_a(10);
  logic.set_decision({kB, kA, 11, false});
  logic.offer(command(kA, 11, 21.0, kRoleShadow));
  EXPECT_FALSE(logic.ready(11)) << "the candidate's command of the cycle is not in yet";
  logic.offer(command(kB, 11, 61.0, kRoleActive));
  EXPECT_TRUE(logic.ready(11));
}

TEST_F(BridgeLogicTest, FallsBackAfterNMissingCyclesHoldsThenTakesTheStandby) {
  start_with_a(10);
  const double held = 10.0 + 10;   // A's last tension (cable 0)
  const int n = params.fallback_after_cycles;
  std::uint64_t k = 11;
  for (int missing = 1; missing <= n; ++missing, ++k) {
    logic.offer(command(kB, k, 50.0 + k, kRoleShadow));
    EXPECT_FALSE(logic.ready(k));
    const CycleOutput& out = logic.complete(k, time_of(k));   // give-up
    EXPECT_EQ(out.mode, Mode::kFailsafeHold) << k;
    EXPECT_DOUBLE_EQ(out.tension_N[0], held);
    EXPECT_EQ(out.source_controller_id, 0u);
    EXPECT_EQ(out.fell_back, missing == n) << k;
    EXPECT_EQ(out.applied_controller_id, missing == n ? kB : kA) << k;
  }
  EXPECT_EQ(logic.counters().fallbacks_total, 1u);
  // B still says shadow for one cycle (it learns of the fallback from motor_state): hold.
  logic.offer(command(kB, k, 50.0 + k, kRoleShadow));
  EXPECT_EQ(logic.complete(k, time_of(k)).mode, Mode::kFailsafeHold);
  EXPECT_DOUBLE_EQ(logic.last().tension_N[0], held);
  ++k;
  logic.offer(command(kB, k, 50.0 + k, kRoleActive));
  const CycleOutput& out = logic.complete(k, time_of(k));
  EXPECT_EQ(out.mode, Mode::kApplying);
  EXPECT_EQ(out.applied_controller_id, kB);
  EXPECT_DOUBLE_EQ(out.tension_N[0], 50.0 + k);
  EXPECT_EQ(logic.counters().cycles_without_command_total, static_cast<std::uint64_t>(n + 1));
  EXPECT_EQ(logic.counters().commands_missing_total, static_cast<std::uint64_t>(n));   // the hold: A's did not come
  // A comes back under the old decision: no switch back to it until a newer decision says so.
  ++k;
  logic.offer(command(kA, k, 10.0 + k, kRoleActive));
  logic.offer(command(kB, k, 50.0 + k, kRoleActive));
  EXPECT_EQ(logic.complete(k, time_of(k)).applied_controller_id, kB);
}

TEST_F(BridgeLogicTest, LivelinessLossFallsBackAtOnce) {
  start_with_a(10);
  logic.note_liveliness_lost();
  logic.offer(command(kB, 11, 61.0, kRoleShadow));
  const CycleOutput& out = logic.complete(11, time_of(11));
  EXPECT_TRUE(out.fell_back);
  EXPECT_EQ(out.applied_controller_id, kB);
}

TEST_F(BridgeLogicTest, LivelinessLossOfAnotherWriterChangesNothing) {
  start_with_a(10);
  logic.note_liveliness_lost();
  logic.offer(command(kA, 11, 21.0));
  logic.complete(11, time_of(11));
  logic.offer(command(kB, 12, 62.0, kRoleShadow));
  const CycleOutput& out = logic.complete(12, time_of(12));   // one missing cycle: hold, no fallback
  EXPECT_FALSE(out.fell_back);
  EXPECT_EQ(out.applied_controller_id, kA);
}

TEST_F(BridgeLogicTest, FailsafeHoldsThenRampsLinearlyToPretension) {
  start_with_a(10);
  logic.set_decision({kA, 0, 11, false});   // no standby: nobody takes over
  const CycleOutput last_applied = logic.last();
  const double hold_s = params.failsafe_hold_s;
  const double ramp_s = params.failsafe_ramp_s;
  const std::uint64_t first_missing = 11;
  const double t0 = time_of(first_missing);
  const auto total = static_cast<std::uint64_t>(std::llround((hold_s + ramp_s) / kPeriod)) + 10;
  int ramp_cycles = 0;
  for (std::uint64_t k = first_missing; k < first_missing + total; ++k) {
    const double t = time_of(k);
    const CycleOutput& out = logic.complete(k, t);
    const double elapsed = t - t0;
    for (int c = 0; c < kCables; ++c) {
      double expected = 0;
      if (elapsed < hold_s) {
        expected = last_applied.tension_N[c];
      } else {
        const double f = std::min(1.0, (elapsed - hold_s) / ramp_s);
        expected = last_applied.tension_N[c] + (params.pretension_N - last_applied.tension_N[c]) * f;
      }
      ASSERT_NEAR(out.tension_N[c], expected, 1e-9) << "cycle " << k << " cable " << c;
      ASSERT_NEAR(out.torque_Nm[c], expected_torque(params, expected), 1e-9);
    }
    if (elapsed < hold_s) ASSERT_EQ(out.mode, Mode::kFailsafeHold) << k;
    else if (elapsed < hold_s + ramp_s - 1e-9) { ASSERT_EQ(out.mode, Mode::kFailsafeRamp) << k; ++ramp_cycles; }
    else ASSERT_EQ(out.mode, Mode::kFailsafePretension) << k;
  }
  EXPECT_NEAR(ramp_cycles, ramp_s / kPeriod, 2);
  // Half-way down the ramp: the mean of the held tension and the pretension.
  BridgeLogic probe(params);
  probe.set_decision({kA, 0, 1, false});
  probe.offer(command(kA, 1, 100.0));
  probe.complete(1, 0.0);
  EXPECT_EQ(probe.complete(2, 1e-3).mode, Mode::kFailsafeHold);   // the hold timer starts here
  const CycleOutput& mid = probe.complete(3, 1e-3 + hold_s + ramp_s / 2);
  EXPECT_EQ(mid.mode, Mode::kFailsafeRamp);
  EXPECT_NEAR(mid.tension_N[0], (100.0 + params.pretension_N) / 2, 1e-9);
}

TEST(BridgeLogicFailsafe, HoldsThePoseACablePayingOutIsPulledBackAndTheRampFollowsThePoseSlowly) {
  BridgeParams p;
  p.failsafe_stiffness_N_per_m = 1000.0;
  p.failsafe_damping_N_s_per_m = 20.0;
  p.command_max_age_cycles = 0;   // as in lockstep: a missing command is missing at once
  p.max_tension_step_N = 0.0;     // the first command jumps from the pretension
  BridgeLogic logic(p);
  logic.set_decision({kA, 0, 1, false});
  const Cable4 angle0{1.0, 2.0, 3.0, 4.0}, still{};
  logic.set_motor_feedback(angle0, still);
  logic.offer(command(kA, 1, 10.0));
  ASSERT_EQ(logic.complete(1, time_of(1)).mode, Mode::kApplying);
  // Commands stop: the pose of the failsafe's first cycle is held.
  const CycleOutput& first = logic.complete(2, time_of(2));
  ASSERT_EQ(first.mode, Mode::kFailsafeHold);
  for (int c = 0; c < kCables; ++c) EXPECT_DOUBLE_EQ(first.tension_N[c], 10.0 + c) << c;
  // Cable 0 paid out 5 mm (angle down by 5 mm / spool radius) and still pays out at 0.1 m/s; cable 1
  // wound in 2 mm: 10 + 1000 x 0.005 + 20 x 0.1 = 17 N, 11 - 1000 x 0.002 = 9 N.
  Cable4 angle = angle0, speed{};
  angle[0] -= 0.005 / p.spool_radius_m;
  speed[0] = -0.1 / p.spool_radius_m;
  angle[1] += 0.002 / p.spool_radius_m;
  logic.set_motor_feedback(angle, speed);
  const CycleOutput& held = logic.complete(3, time_of(3));
  EXPECT_EQ(held.mode, Mode::kFailsafeHold);
  EXPECT_NEAR(held.tension_N[0], 17.0, 1e-9);
  EXPECT_NEAR(held.tension_N[1], 9.0, 1e-9);
  EXPECT_NEAR(held.tension_N[2], 12.0, 1e-9);
  // Far from the held pose (1 m wound in, a drive that lost its zero): the spring takes at most
  // max_spring_N, and never below zero tension.
  Cable4 far = angle0;
  far[3] += 1.0 / p.spool_radius_m;
  logic.set_motor_feedback(far, still);
  EXPECT_NEAR(logic.complete(4, time_of(4)).tension_N[3], 13.0 - p.failsafe_max_spring_N, 1e-9);
  p.failsafe_max_spring_N = 100.0;
  BridgeLogic strong(p);
  strong.set_decision({kA, 0, 1, false});
  strong.set_motor_feedback(angle0, still);
  strong.offer(command(kA, 1, 10.0));
  strong.complete(1, time_of(1));
  strong.complete(2, time_of(2));
  strong.set_motor_feedback(far, still);
  EXPECT_EQ(strong.complete(3, time_of(3)).tension_N[3], 0.0);
  // A non-finite reading: the tensions alone, no NaN.
  Cable4 bad = angle;
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  logic.set_motor_feedback(bad, speed);
  const CycleOutput& blind = logic.complete(5, time_of(5));
  for (int c = 0; c < kCables; ++c) EXPECT_DOUBLE_EQ(blind.tension_N[c], 10.0 + c) << c;
  // The ramp: the set point follows the pose at failsafe_relax_mps of cable. 0.498 s after the
  // last hold cycle, cable 0's set point moved 0.498 mm of its 5 mm towards the pose; the tension is
  // 1 ms down the 20 s ramp.
  ASSERT_DOUBLE_EQ(p.failsafe_relax_mps, 1e-3);
  ASSERT_DOUBLE_EQ(p.pretension_N, 2.0);
  logic.set_motor_feedback(angle, speed);
  const double ramp_start_s = time_of(2) + p.failsafe_hold_s;
  const CycleOutput& ramp = logic.complete(6, ramp_start_s + 1e-3);
  EXPECT_EQ(ramp.mode, Mode::kFailsafeRamp);
  const double followed_m = p.failsafe_relax_mps * (ramp_start_s + 1e-3 - time_of(5));
  const double ramped_N = 10.0 + (p.pretension_N - 10.0) * 1e-3 / p.failsafe_ramp_s;
  EXPECT_NEAR(ramp.tension_N[0], ramped_N + 1000.0 * (0.005 - followed_m) + 20.0 * 0.1, 1e-9);
  // Half-way down the ramp the set point has caught up with the pose: the damper alone is left on
  // cable 0, on half-way tensions: (10 + 2) / 2 + 20 x 0.1 = 8 N.
  const CycleOutput& mid = logic.complete(7, ramp_start_s + p.failsafe_ramp_s / 2);
  EXPECT_EQ(mid.mode, Mode::kFailsafeRamp);
  EXPECT_NEAR(mid.tension_N[0], 8.0, 1e-9);
  // After the ramp: the pretension, the set point still following the pose.
  const CycleOutput& end = logic.complete(8, ramp_start_s + p.failsafe_ramp_s + 1.0);
  EXPECT_EQ(end.mode, Mode::kFailsafePretension);
  EXPECT_NEAR(end.tension_N[0], p.pretension_N + 20.0 * 0.1, 1e-9);
  EXPECT_NEAR(end.tension_N[2], p.pretension_N, 1e-9);
}

// Readings are untrusted input: finite ones that overflow the spring, and a NaN plant time, must
// leave the tensions finite and the set point moving.
TEST(BridgeLogicFailsafe, AnOverflowingReadingOrANaNTimeNeverGivesANaNTension) {
  BridgeParams p;
  p.command_max_age_cycles = 0;
  BridgeLogic logic(p);
  logic.set_decision({kA, 0, 1, false});
  logic.set_motor_feedback({0.0, 0.0, 0.0, 0.0}, {0.0, 0.0, 0.0, 0.0});
  logic.offer(command(kA, 1, 5.0));
  logic.complete(1, time_of(1));
  logic.complete(2, time_of(2));   // the failsafe's first cycle: the set point
  logic.set_motor_feedback({-1e304, 1e304, 0.0, 0.0}, {1e308, -1e308, 0.0, 0.0});
  const CycleOutput& huge = logic.complete(3, time_of(3));
  for (int c = 0; c < kCables; ++c) EXPECT_TRUE(std::isfinite(huge.tension_N[c])) << c;
  logic.set_motor_feedback({0.0, 0.0, 0.0, 0.0}, {0.0, 0.0, 0.0, 0.0});
  const CycleOutput& nan_time = logic.complete(4, std::numeric_limits<double>::quiet_NaN());
  for (int c = 0; c < kCables; ++c) EXPECT_TRUE(std::isfinite(nan_time.tension_N[c])) << c;
  // After the hold the set point still follows the pose: 1 s into the ramp, a cable 0.5 mm paid out
  // from its set point is followed within the step (relax_mps x 1 s = 1 mm): only the damper is left.
  Cable4 out{};
  out[0] = -0.0005 / p.spool_radius_m;
  logic.set_motor_feedback(out, {0.0, 0.0, 0.0, 0.0});
  const CycleOutput& ramp = logic.complete(5, time_of(2) + p.failsafe_hold_s + 1.0);
  EXPECT_EQ(ramp.mode, Mode::kFailsafeRamp);
  EXPECT_NEAR(ramp.tension_N[0], 5.0 + (p.pretension_N - 5.0) * 1.0 / p.failsafe_ramp_s, 1e-9);
}

TEST_F(BridgeLogicTest, NotActiveCommandsAreNotAppliedAndDoNotTriggerFallback) {
  start_with_a(10);
  for (std::uint64_t k = 11; k <= 20; ++k) {
    logic.offer(command(kA, k, 10.0 + k, kRoleActive, k % 2 ? kUpdateNotActive : kUpdateInvalidInput));
    logic.offer(command(kB, k, 50.0 + k, kRoleShadow));
    EXPECT_TRUE(logic.ready(k));
    const CycleOutput& out = logic.complete(k, time_of(k));
    EXPECT_EQ(out.mode, Mode::kFailsafeHold);
    EXPECT_DOUBLE_EQ(out.tension_N[0], 20.0);
    EXPECT_EQ(out.applied_controller_id, kA);
  }
  EXPECT_EQ(logic.counters().cycles_without_command_total, 10u);
  EXPECT_EQ(logic.counters().commands_missing_total, 0u);   // sent, only not applicable: no starvation
  EXPECT_EQ(logic.counters().fallbacks_total, 0u);
  logic.offer(command(kA, 21, 31.0, kRoleActive, kUpdateTensionSaturated));
  EXPECT_EQ(logic.complete(21, time_of(21)).mode, Mode::kApplying);
}

TEST_F(BridgeLogicTest, EstopCommandsZeroTorqueAtOnceAndRampsUpAfterwards) {
  start_with_a(10);
  logic.set_decision({kA, kB, 1000, true});   // the flag acts before the effective cycle
  EXPECT_TRUE(logic.ready(11));
  logic.offer(command(kA, 11, 21.0));
  const CycleOutput& out = logic.complete(11, time_of(11));
  EXPECT_EQ(out.mode, Mode::kEstop);
  for (int c = 0; c < kCables; ++c) EXPECT_EQ(out.torque_Nm[c], 0.0);
  EXPECT_EQ(logic.counters().estop_cycles_total, 1u);
  logic.set_decision({0, 0, 0, false});   // cleared, nobody commanding: from zero to pretension
  const CycleOutput& after = logic.complete(12, time_of(12));
  EXPECT_EQ(after.mode, Mode::kFailsafeHold);
  EXPECT_EQ(after.tension_N[0], 0.0);
  const CycleOutput& end = logic.complete(13, time_of(12) + params.failsafe_hold_s + params.failsafe_ramp_s);
  EXPECT_EQ(end.mode, Mode::kFailsafePretension);
  EXPECT_DOUBLE_EQ(end.tension_N[0], params.pretension_N);
}

TEST_F(BridgeLogicTest, RejectsNonFiniteNegativeAndTooLargeTensions) {
  start_with_a(10);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const double bad : {nan, inf, -inf, -0.1, params.max_tension_N + 1e-6}) {
    CableCommand c = command(kA, 11, 20.0);
    c.tension_N[2] = bad;
    EXPECT_EQ(logic.offer(c), Offer::kRejected) << bad;
  }
  CableCommand force = command(kA, 11, 20.0);
  force.task_force_N[1] = nan;
  EXPECT_EQ(logic.offer(force), Offer::kRejected);
  CableCommand other = command(kA, 11, 20.0);
  other.other_fields_finite = false;
  EXPECT_EQ(logic.offer(other), Offer::kRejected);
  EXPECT_EQ(logic.counters().commands_rejected_total, 7u);
  CableCommand edge = command(kA, 11, 0.0);
  edge.tension_N = {0.0, params.max_tension_N, 0.0, params.max_tension_N};
  EXPECT_EQ(logic.offer(edge), Offer::kStored) << "the limits themselves are allowed";
  // A rogue id with a valid command is ignored, not applied.
  EXPECT_EQ(logic.offer(command(kRogue, 11, 99.0)), Offer::kIgnored);
  EXPECT_EQ(logic.counters().commands_ignored_total, 1u);
  const CycleOutput& out = logic.complete(11, time_of(11));
  EXPECT_EQ(out.source_controller_id, kA);
  EXPECT_DOUBLE_EQ(out.tension_N[1], params.max_tension_N);
  EXPECT_EQ(logic.offer(command(kA, 11, 5.0)), Offer::kStale);
}

TEST_F(BridgeLogicTest, TorqueIsClampedAtTheLimitAndCounted) {
  BridgeParams p;
  p.max_tension_N = 1000.0;   // allows commands beyond the motor's limit
  p.max_tension_step_N = 0.0;   // straight from pretension to them
  p.max_tension_spread_N = 0.0;
  BridgeLogic l(p);
  l.set_decision({kA, 0, 1, false});
  CableCommand c = command(kA, 1, 0.0);
  c.tension_N = {500.0, 10.0, 360.0, 400.0};
  l.offer(c);
  const CycleOutput& out = l.complete(1, 0.0);
  EXPECT_DOUBLE_EQ(out.torque_Nm[0], p.torque_limit_Nm);
  EXPECT_DOUBLE_EQ(out.torque_Nm[1], expected_torque(p, 10.0));
  EXPECT_NEAR(out.torque_Nm[2], p.torque_limit_Nm, 1e-12);
  EXPECT_DOUBLE_EQ(out.torque_Nm[3], p.torque_limit_Nm);
  EXPECT_EQ(out.clamped_mask, 0b1001u);
  EXPECT_EQ(l.counters().torque_clamps_total, 2u);
}

// Issue 14: a forged 300 N on one cable was applied as it came. An applied command moves a tension by
// at most max_tension_step_N a cycle (10 N; the controllers' largest step in a lockstep run is 1.4 N).
TEST(BridgeLogicStep, AnAppliedTensionMovesAtMostTheStepLimitACycleAndIsCounted) {
  const BridgeParams p;
  ASSERT_DOUBLE_EQ(p.max_tension_step_N, 10.0);
  BridgeLogic l(p);
  l.set_decision({kA, 0, 1, false});
  l.offer(command(kA, 1, 9.0));   // 9, 10, 11, 12 N from the 2 N pretension: within the step
  const CycleOutput& one = l.complete(1, time_of(1));
  EXPECT_DOUBLE_EQ(one.tension_N[0], 9.0);
  EXPECT_DOUBLE_EQ(one.tension_N[3], 12.0);
  EXPECT_EQ(l.counters().tension_step_clamps_total, 0u);
  CableCommand forged = command(kA, 2, 0.0);
  forged.tension_N = {300.0, 10.0, 11.0, 0.0};
  l.offer(forged);
  const CycleOutput& two = l.complete(2, time_of(2));
  EXPECT_DOUBLE_EQ(two.tension_N[0], 19.0);
  EXPECT_DOUBLE_EQ(two.tension_N[1], 10.0);
  EXPECT_DOUBLE_EQ(two.tension_N[3], 2.0) << "down from 12 N by at most 10 N";
  EXPECT_EQ(l.counters().tension_step_clamps_total, 2u);
  l.offer(command(kA, 3, 20.0));
  EXPECT_DOUBLE_EQ(l.complete(3, time_of(3)).tension_N[0], 20.0) << "within the step again";
}

// Issue 14: single-cable tensions of 180-300 N, inside the 0-360 N window, made the simulated robot
// diverge; one cable 40 N above the others does (failsafe_test.cpp measures the limit's margin).
TEST(BridgeLogicSpread, NoAppliedTensionIsMoreThanTheSpreadAboveTheLowestAndEachClampIsCounted) {
  BridgeParams p;
  p.max_tension_step_N = 0.0;   // the spread alone
  p.command_max_age_cycles = 0;
  ASSERT_DOUBLE_EQ(p.max_tension_spread_N, 20.0);
  BridgeLogic l(p);
  l.set_decision({kA, 0, 1, false});
  CableCommand forged = command(kA, 1, 0.0);
  forged.tension_N = {300.0, 3.0, 40.0, 22.0};
  l.offer(forged);
  const CycleOutput& one = l.complete(1, time_of(1));
  EXPECT_EQ(one.mode, Mode::kApplying);
  EXPECT_DOUBLE_EQ(one.tension_N[0], 23.0);
  EXPECT_DOUBLE_EQ(one.tension_N[1], 3.0);
  EXPECT_DOUBLE_EQ(one.tension_N[2], 23.0);
  EXPECT_DOUBLE_EQ(one.tension_N[3], 22.0) << "within the spread: untouched";
  EXPECT_EQ(l.counters().tension_spread_clamps_total, 2u);
  l.offer(command(kA, 2, 10.0));   // 10..13 N: within it
  const CycleOutput& two = l.complete(2, time_of(2));
  EXPECT_DOUBLE_EQ(two.tension_N[3], 13.0);
  EXPECT_EQ(l.counters().tension_spread_clamps_total, 2u);
  // The failsafe's hold too: its spring adds to the last tensions, the spread still holds.
  l.set_motor_feedback({0.0, 0.0, 0.0, 0.0}, {0.0, 0.0, 0.0, 0.0});
  l.complete(3, time_of(3));
  l.set_motor_feedback({-10.0, 0.0, 0.0, 0.0}, {-10.0, 0.0, 0.0, 0.0});   // cable 0 pays out fast
  const CycleOutput& held = l.complete(4, time_of(4));
  EXPECT_EQ(held.mode, Mode::kFailsafeHold);
  EXPECT_LE(held.tension_N[0] - std::min({held.tension_N[1], held.tension_N[2], held.tension_N[3]}), 20.0 + 1e-9);
  p.max_tension_spread_N = 0.0;   // off
  BridgeLogic off(p);
  off.set_decision({kA, 0, 1, false});
  forged.cycle = 1;
  off.offer(forged);
  EXPECT_DOUBLE_EQ(off.complete(1, time_of(1)).tension_N[0], 300.0);
}

TEST(BridgeLogicRandom, GarbageInNeverGivesANaNOrATorqueBeyondTheLimit) {
  BridgeParams p;
  p.max_tension_N = 1e4;   // let valid-but-huge tensions through to the clamp too
  BridgeLogic logic(p);
  std::mt19937_64 rng(12345);
  std::uniform_int_distribution<int> pick(0, 9);
  std::uniform_real_distribution<double> value(-2000.0, 2e4);
  const std::uint32_t ids[] = {0, kA, kB, kRogue};
  const double specials[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity(), -0.0, 1e308, -1e308,
                             std::numeric_limits<double>::denorm_min()};
  auto garbage = [&]() { return pick(rng) < 3 ? specials[pick(rng) % 7] : value(rng); };
  std::uint64_t k = 1;
  for (int step = 0; step < 20000; ++step) {
    if (pick(rng) == 0) {
      logic.set_decision({ids[pick(rng) % 4], ids[pick(rng) % 4], k + pick(rng) - 3, pick(rng) == 0});
    }
    const int n_cmds = pick(rng) % 4;
    for (int i = 0; i < n_cmds; ++i) {
      CableCommand c;
      c.controller_id = ids[pick(rng) % 4];
      c.cycle = k + pick(rng) - 5;
      c.role = static_cast<std::uint32_t>(pick(rng) % 3);
      c.update_status = static_cast<std::uint32_t>(pick(rng) % 6);
      for (double& t : c.tension_N) t = garbage();
      for (double& f : c.task_force_N) f = garbage();
      c.other_fields_finite = pick(rng) != 0;
      logic.offer(c);
      if (pick(rng) == 0) logic.note_liveliness_lost();
    }
    const double t_s = pick(rng) == 0 ? garbage() : static_cast<double>(k) * 1e-3;
    (void)logic.ready(k);
    const CycleOutput& out = logic.complete(k, t_s);
    for (int c = 0; c < kCables; ++c) {
      ASSERT_TRUE(std::isfinite(out.torque_Nm[c])) << "step " << step;
      ASSERT_LE(std::abs(out.torque_Nm[c]), p.torque_limit_Nm) << "step " << step;
      ASSERT_TRUE(std::isfinite(out.tension_N[c])) << "step " << step;
    }
    k += 1 + (pick(rng) == 0 ? 2 : 0);
  }
  EXPECT_GT(logic.counters().commands_rejected_total, 0u);
  EXPECT_GT(logic.counters().commands_applied_total, 0u);
}

}  // namespace
}  // namespace cdcr::bridge
