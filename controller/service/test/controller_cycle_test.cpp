// ControllerCycle without DDS: roles from active_controller and motor_state, the bumpless switch at
// effective_cycle, fallback via applied_controller_id, idle references, rogue references, gaps.

#include <cmath>
#include <cstdio>
#include <limits>

#include <gtest/gtest.h>

#include "config/config.hpp"

#include "cycle_harness.hpp"

namespace cdcr::control::service_test {
namespace {

ControllerServiceConfig default_config() { return ControllerServiceConfig::from_config(config::ConfigFile::load("")); }
/// As the service configures its cycle in lockstep: every input of the cycle or nothing.
ControllerServiceConfig lockstep_config() {
  ControllerServiceConfig c = default_config();
  c.settings.stale_input_max_cycles = 0;
  return c;
}

struct Pair {
  explicit Pair(const ControllerServiceConfig& config = default_config())
      : a("fnitsmc", dds::controller_id_of("A"), config), b("ann-fnitsmc", dds::controller_id_of("B"), config) {}
  ControllerCycle a;
  ControllerCycle b;
  Rig rig;
  msg::CableCmd cmd_a, cmd_b;

  /// One cycle with both controllers computing; `a_alive` false: A's process is dead.
  void cycle(std::uint64_t k, bool a_alive = true) {
    msg::TipState tip;
    msg::Reference ref;
    msg::MotorState motor;
    rig.inputs(k, tip, ref, motor);
    if (a_alive) a.step(k, &tip, &ref, &motor, &rig.active(), cmd_a);
    b.step(k, &tip, &ref, &motor, &rig.active(), cmd_b);
  }
};

void expect_config_error(const std::string& text, const std::string& message) {
  try {
    (void)ControllerServiceConfig::from_config(config::ConfigFile::parse(text, "test.yaml"));
    ADD_FAILURE() << "accepted: " << text;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
  }
}

TEST(ControllerCycle, ConfigurationRejectsUnknownKeysAndAlgorithms) {
  expect_config_error("controller_service: {period_s: 0.001, typo_s: 1}", "test.yaml: controller_service.typo_s: unknown key");
  expect_config_error("controller_service: {period_s: 0.5}", "test.yaml: controller_service.period_s = 0.5 is outside [1e-05, 0.1]");
  expect_config_error("controllers: {fnitsmc: {no_such_gain: 1}}", "test.yaml: controllers.fnitsmc.no_such_gain: unknown key");
  expect_config_error("controllers: {fnitsmc: {phi1: -1}}", "test.yaml: controllers.fnitsmc.phi1 = -1 must be > 0");
  EXPECT_THROW(ControllerCycle("lqr", 1, default_config()), std::invalid_argument);
}

// The print of a configuration reads back to the same configuration (cdcr-controller --print-config).
TEST(ControllerCycle, PrintedConfigurationReadsBackTheSame) {
  const auto c = ControllerServiceConfig::from_config(
      config::ConfigFile::parse("controller_service: {period_s: 0.002}\ncontrollers: {pid: {kp_per_s2: 30}}", "test.yaml"));
  const std::string printed = c.print();
  EXPECT_NE(printed.find("  period_s: 0.002"), std::string::npos) << printed;
  EXPECT_NE(printed.find("    kp_per_s2: 30.0"), std::string::npos) << printed;
  EXPECT_EQ(ControllerServiceConfig::from_config(config::ConfigFile::parse(printed, "printed")).print(), printed);
}

// Switch A -> B at E: B re-activates from motor_state (A's T0 and tensions of E-1) plus its own
// shadow-learned weights; the command the bridge applies is continuous.
TEST(ControllerCycle, SwitchAtEffectiveCycleIsBumpless) {
  Pair p;
  p.rig.active().active_id(p.a.wire_id());
  p.rig.active().standby_id(p.b.wire_id());
  p.rig.active().effective_cycle(1);
  constexpr std::uint64_t kE = 1500, kEnd = 2000;
  double max_step_a_N = 0;
  Vec3 t0_applied_prev = Vec3::Zero();
  double jump_N = -1, shadow_gap_N = 0;
  std::uint64_t b_handovers_before = 0;
  for (std::uint64_t k = 1; k <= kEnd; ++k) {
    if (k == kE - 10) {   // the supervisor announces the switch ahead of E
      p.rig.active().active_id(p.b.wire_id());
      p.rig.active().standby_id(p.a.wire_id());
      p.rig.active().effective_cycle(kE);
    }
    if (k == kE) b_handovers_before = p.b.counters().handovers_total;
    p.cycle(k);
    // The bridge: B's command from E on once it says ROLE_ACTIVE, else A's.
    const bool use_b = k >= kE && p.cmd_b.role() == msg::ROLE_ACTIVE;
    const msg::CableCmd& applied = use_b ? p.cmd_b : p.cmd_a;
    if (k < kE) {
      EXPECT_EQ(p.cmd_a.role(), msg::ROLE_ACTIVE) << k;
      EXPECT_EQ(p.cmd_b.role(), msg::ROLE_SHADOW) << k;
      EXPECT_EQ(p.cmd_b.update_status(), msg::UPDATE_OK) << k;   // the shadow computes every cycle
      // A's own cycle-to-cycle T0 change over the 200 cycles before the switch (past the transient).
      if (k + 200 >= kE) max_step_a_N = std::max(max_step_a_N, (task_force(p.cmd_a) - t0_applied_prev).norm());
      if (k == kE - 1) shadow_gap_N = (task_force(p.cmd_b) - task_force(p.cmd_a)).norm();
    }
    if (k == kE) {
      EXPECT_TRUE(use_b);
      jump_N = (task_force(p.cmd_b) - t0_applied_prev).norm();
      EXPECT_EQ(p.b.counters().handovers_total, b_handovers_before + 1);
    }
    if (k == kE + 1) {
      EXPECT_EQ(p.cmd_a.role(), msg::ROLE_SHADOW);
      EXPECT_EQ(p.cmd_b.role(), msg::ROLE_ACTIVE);
    }
    t0_applied_prev = task_force(applied);
    p.rig.apply(k, applied);
  }
  std::printf("[switch] |T0_B(E) - T0_A(E-1)| = %.2e N; A's largest step before = %.2e N; "
              "shadow B's T0 differed by %.2e N at E-1; final error %.2f mm\n",
              jump_N, max_step_a_N, shadow_gap_N, p.rig.error_m(kEnd) * 1e3);
  // Tolerance: the switch may not jump more than A itself moves T0 in one cycle (its largest step
  // over the 200 cycles before E). Measured: jump 0 (B's first command reproduces the handed-over T0),
  // A's step ~1e-3 N, while the shadow's own T0 was ~0.1 N away: without the handover the check fails.
  EXPECT_LE(jump_N, max_step_a_N);
  EXPECT_GT(shadow_gap_N, 10.0 * max_step_a_N);
  EXPECT_LT(p.rig.error_m(kEnd), 0.01);
}

// Fallback: A dies; after 3 cycles without its command the bridge applies the standby B, which
// sees applied_controller_id == B, turns active and takes over from the held tensions.
TEST(ControllerCycle, FallbackViaAppliedControllerId) {
  Pair p;
  p.rig.active().active_id(p.a.wire_id());
  p.rig.active().standby_id(p.b.wire_id());
  p.rig.active().effective_cycle(1);
  constexpr std::uint64_t kDeath = 1000, kFallbackAfter = 3, kEnd = 1400;
  Vec3 held_t0 = Vec3::Zero();
  for (std::uint64_t k = 1; k <= kEnd; ++k) {
    const bool a_alive = k < kDeath;
    if (k == kDeath + kFallbackAfter) p.rig.applied_id = p.b.wire_id();   // bridge: fall back to standby
    p.cycle(k, a_alive);
    if (a_alive) {
      EXPECT_EQ(p.cmd_b.role(), msg::ROLE_SHADOW) << k;
      p.rig.apply(k, p.cmd_a);
      held_t0 = task_force(p.cmd_a);
    } else if (k < kDeath + kFallbackAfter) {
      EXPECT_EQ(p.cmd_b.role(), msg::ROLE_SHADOW) << k;
      p.rig.hold(k);
    } else {
      EXPECT_EQ(p.cmd_b.role(), msg::ROLE_ACTIVE) << k;   // active_id still names A: applied id wins
      if (k == kDeath + kFallbackAfter) {
        EXPECT_EQ(p.b.counters().handovers_total, 1u);
        // Bumpless w.r.t. the held command (three held cycles: bound 5x the switch tolerance scale).
        EXPECT_LT((task_force(p.cmd_b) - held_t0).norm(), 0.05) << "held " << held_t0.transpose();
      }
      p.rig.apply(k, p.cmd_b);
    }
  }
  EXPECT_LT(p.rig.error_m(kEnd), 0.01);
}

TEST(ControllerCycle, IdleReferenceGivesNotActiveWithLastTensionsThenActivatesFresh) {
  Pair p;
  p.rig.active().active_id(p.a.wire_id());
  p.rig.active().effective_cycle(1);
  msg::TipState tip;
  msg::Reference ref;
  msg::MotorState motor;
  std::uint64_t k = 1;
  for (; k <= 200; ++k) {
    p.rig.inputs(k, tip, ref, motor);
    p.a.step(k, &tip, &ref, &motor, &p.rig.active(), p.cmd_a);
    ASSERT_EQ(p.cmd_a.update_status(), msg::UPDATE_OK);
    p.rig.apply(k, p.cmd_a);
  }
  const Vec4 last = tensions(p.cmd_a);
  const std::uint64_t updates = p.a.counters().updates_total, activations = p.a.counters().activations_total;
  p.rig.trajectory_id = 0;
  for (; k <= 210; ++k) {
    p.rig.inputs(k, tip, ref, motor);
    p.a.step(k, &tip, &ref, &motor, &p.rig.active(), p.cmd_a);
    EXPECT_EQ(p.cmd_a.update_status(), msg::UPDATE_NOT_ACTIVE);
    EXPECT_EQ(tensions(p.cmd_a), last);
    EXPECT_EQ(p.cmd_a.header().cycle(), k);
    EXPECT_EQ(p.a.lifecycle(), msg::LIFECYCLE_INACTIVE);
    p.rig.hold(k);
  }
  EXPECT_EQ(p.a.counters().updates_total, updates);   // no update() on an idle reference
  EXPECT_EQ(p.a.counters().not_active_total, 10u);
  p.rig.trajectory_id = 7;
  p.rig.inputs(k, tip, ref, motor);
  p.a.step(k, &tip, &ref, &motor, &p.rig.active(), p.cmd_a);
  EXPECT_EQ(p.cmd_a.update_status(), msg::UPDATE_OK);
  EXPECT_EQ(p.a.counters().activations_total, activations + 1);
  EXPECT_EQ(p.a.lifecycle(), msg::LIFECYCLE_ACTIVE);
  EXPECT_EQ(p.a.counters().handovers_total, 0u);   // fresh: activate(first, nullptr)
}

TEST(ControllerCycle, RogueReferencesAreRejectedAndCounted) {
  Pair p;
  p.rig.active().active_id(p.a.wire_id());
  p.rig.active().effective_cycle(1);
  msg::TipState tip;
  msg::Reference ref;
  msg::MotorState motor;
  std::uint64_t k = 1;
  for (; k <= 100; ++k) {
    p.rig.inputs(k, tip, ref, motor);
    p.a.step(k, &tip, &ref, &motor, &p.rig.active(), p.cmd_a);
    p.rig.apply(k, p.cmd_a);
  }
  const Vec4 last = tensions(p.cmd_a);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double length = nominal().params().rest_length_m;
  struct Rogue {
    std::array<double, 3> p;
    double t_s;
  };
  const Rogue rogues[] = {
      {{nan, 0.0, 0.1}, 0.1},                       // non-finite position
      {{0.2, 0.0, 0.1}, std::numeric_limits<double>::infinity()},  // non-finite time
      {{0.0, 0.0, 1.1 * length}, 0.1},              // beyond the backbone's length
      {{0.0, 0.0, 0.0}, 0.1},                       // the base: no arc reaches it
      {{0.1, 0.0, -0.05}, 0.1},                     // below the base beside the axis: unreachable
  };
  std::uint64_t n = 0;
  for (const Rogue& r : rogues) {
    p.rig.inputs(k, tip, ref, motor);
    ref.p_WT_m() = r.p;
    ref.t_s(r.t_s);
    p.a.step(k, &tip, &ref, &motor, &p.rig.active(), p.cmd_a);
    ++n;
    EXPECT_EQ(p.cmd_a.update_status(), msg::UPDATE_INVALID_INPUT) << n;
    EXPECT_EQ(tensions(p.cmd_a), last) << n;
    EXPECT_EQ(p.a.counters().rejected_references_total, n);
    EXPECT_EQ(p.a.counters().invalid_inputs_total, n);
    EXPECT_STRNE(p.a.last_rejection(), "");
    p.rig.hold(k);
    ++k;
  }
  // A rogue velocity is caught too.
  p.rig.inputs(k, tip, ref, motor);
  ref.v_WT_mps()[1] = nan;
  p.a.step(k, &tip, &ref, &motor, &p.rig.active(), p.cmd_a);
  EXPECT_EQ(p.cmd_a.update_status(), msg::UPDATE_INVALID_INPUT);
  p.rig.hold(k++);
  // The next valid reference continues (re-activation from what the bridge held).
  p.rig.inputs(k, tip, ref, motor);
  p.a.step(k, &tip, &ref, &motor, &p.rig.active(), p.cmd_a);
  EXPECT_EQ(p.cmd_a.update_status(), msg::UPDATE_OK);
  EXPECT_LT((tensions(p.cmd_a) - last).norm(), 0.5);
}

TEST(ControllerCycle, MissingInputHoldsAndAGapReactivatesWithAHandover) {
  Pair p(lockstep_config());
  p.rig.active().active_id(p.a.wire_id());
  p.rig.active().effective_cycle(1);
  msg::TipState tip;
  msg::Reference ref;
  msg::MotorState motor;
  std::uint64_t k = 1;
  for (; k <= 500; ++k) {
    p.rig.inputs(k, tip, ref, motor);
    p.a.step(k, &tip, &ref, &motor, &p.rig.active(), p.cmd_a);
    p.rig.apply(k, p.cmd_a);
  }
  const Vec4 last = tensions(p.cmd_a);
  const Vec3 last_t0 = task_force(p.cmd_a);
  // Cycle 501 given up without its tip state.
  p.rig.inputs(k, tip, ref, motor);
  p.a.step(k, nullptr, &ref, &motor, &p.rig.active(), p.cmd_a);
  EXPECT_EQ(p.cmd_a.update_status(), msg::UPDATE_INVALID_INPUT);
  EXPECT_EQ(tensions(p.cmd_a), last);
  EXPECT_EQ(p.a.counters().input_deadline_misses_total, 1u);
  EXPECT_EQ(p.cmd_a.header().origin_stamp_ns(), 0u);  // nothing to trace back to without the tip state
  p.rig.hold(k++);
  // Cycle 502 is missing entirely (the process was stalled), 503 arrives: a gap.
  p.rig.hold(k++);
  const std::uint64_t activations = p.a.counters().activations_total, handovers = p.a.counters().handovers_total;
  p.rig.inputs(k, tip, ref, motor);
  p.a.step(k, &tip, &ref, &motor, &p.rig.active(), p.cmd_a);
  EXPECT_EQ(p.cmd_a.update_status(), msg::UPDATE_OK);
  EXPECT_EQ(p.a.counters().activations_total, activations + 1);
  EXPECT_EQ(p.a.counters().handovers_total, handovers + 1);
  EXPECT_EQ(p.cmd_a.header().origin_stamp_ns(), tip.header().origin_stamp_ns());
  // Continuous with what the bridge held (T0 of cycle 500), within the switch test's scale.
  EXPECT_LT((task_force(p.cmd_a) - last_t0).norm(), 0.05);
}

// Wall clock: a missing input is stood in for by the newest one received, up to
// stale_input_max_cycles (2) old, and counted; the stand-in motor_state's clock is advanced by the
// cycles it lags. Older than that, the cycle is held as in lockstep.
TEST(ControllerCycle, MissingInputIsStoodInForByTheNewestOneUpToItsAgeLimit) {
  ControllerCycle c("fnitsmc", 9, default_config());
  ASSERT_EQ(default_config().settings.stale_input_max_cycles, 2);
  Rig rig;
  rig.active().active_id(9);
  rig.active().effective_cycle(1);
  msg::TipState tip, tip_stale;
  msg::Reference ref;
  msg::MotorState motor;
  msg::CableCmd cmd;
  std::uint64_t k = 1;
  for (; k <= 300; ++k) {
    rig.inputs(k, tip, ref, motor);
    c.step(k, &tip, &ref, &motor, &rig.active(), cmd);
    rig.apply(k, cmd);
  }
  tip_stale = tip;   // of cycle 300
  const std::uint64_t updates = c.counters().updates_total;
  // Cycle 301 without its tip state, 302 without tip state and motor state: computed on the stand-ins.
  rig.inputs(k, tip, ref, motor);
  c.step(k, nullptr, &ref, &motor, &rig.active(), cmd);
  EXPECT_EQ(cmd.update_status(), msg::UPDATE_OK);
  EXPECT_EQ(cmd.header().origin_stamp_ns(), tip_stale.header().origin_stamp_ns());   // traced to the sample used
  EXPECT_EQ(c.counters().stale_inputs_total, 1u);
  rig.apply(k++, cmd);
  rig.inputs(k, tip, ref, motor);
  c.step(k, nullptr, &ref, nullptr, &rig.active(), cmd);
  EXPECT_EQ(cmd.update_status(), msg::UPDATE_OK);
  EXPECT_EQ(c.counters().stale_inputs_total, 3u);
  EXPECT_EQ(c.counters().dt_fallbacks_total, 0u);   // the stand-in's clock advanced: dt stays the period
  EXPECT_EQ(c.counters().updates_total, updates + 2);
  EXPECT_EQ(c.counters().invalid_inputs_total, 0u);
  rig.apply(k++, cmd);
  // Cycle 303: the newest tip state is of 300, three cycles old: beyond the limit, the cycle is held.
  rig.inputs(k, tip, ref, motor);
  c.step(k, nullptr, &ref, &motor, &rig.active(), cmd);
  EXPECT_EQ(cmd.update_status(), msg::UPDATE_INVALID_INPUT);
  EXPECT_EQ(c.counters().input_deadline_misses_total, 1u);
  EXPECT_EQ(c.counters().stale_inputs_total, 3u);
  rig.hold(k++);
  // The next complete cycle computes again (re-activated: the held cycle broke the continuity).
  const std::uint64_t activations = c.counters().activations_total;
  rig.inputs(k, tip, ref, motor);
  c.step(k, &tip, &ref, &motor, &rig.active(), cmd);
  EXPECT_EQ(cmd.update_status(), msg::UPDATE_OK);
  EXPECT_EQ(c.counters().activations_total, activations + 1);
  rig.apply(k++, cmd);
  // Two cycles never emitted at all (the join skipped them), then a complete one: continued, not
  // re-activated, as the bridge stood in this controller's command meanwhile.
  rig.hold(k++);
  rig.hold(k++);
  rig.inputs(k, tip, ref, motor);
  c.step(k, &tip, &ref, &motor, &rig.active(), cmd);
  EXPECT_EQ(cmd.update_status(), msg::UPDATE_OK);
  EXPECT_EQ(c.counters().activations_total, activations + 1);
  EXPECT_EQ(c.counters().dt_fallbacks_total, 0u);
}

TEST(ControllerCycle, NonUniformTimeFallsBackToTheNominalPeriodAndCounts) {
  ControllerCycle c("pid", 5, default_config());
  Rig rig;
  msg::TipState tip;
  msg::Reference ref;
  msg::MotorState motor;
  msg::CableCmd cmd;
  for (std::uint64_t k = 1; k <= 5; ++k) {
    rig.inputs(k, tip, ref, motor);
    if (k == 4) motor.t_s(motor.t_s() + 0.5);   // a jump beyond 0.1 s, then back (negative)
    c.step(k, &tip, &ref, &motor, nullptr, cmd);
    EXPECT_EQ(cmd.role(), msg::ROLE_SHADOW);   // no active_controller yet, not applied: shadow
    EXPECT_EQ(cmd.update_status(), msg::UPDATE_OK);
    rig.hold(k);
  }
  EXPECT_EQ(c.counters().dt_fallbacks_total, 2u);   // into cycle 4 and back out of it
}

}  // namespace
}  // namespace cdcr::control::service_test
