// Issue 14, "a failsafe that keeps the robot still": what the bridge's failsafe does to the robot when
// every controller stops commanding in the middle of the circle. The offline study's closed loop
// (the physical plant under water, the controller, 1 kHz) with the bridge's own logic (BridgeLogic,
// the deployed parameters of deploy/config/system.yaml) between the controller and the motors; the
// commands stop at kStop_s. Measured on the true tip (the plant's), from where it was when they stopped.
// The study's plant is the one cdcr-plant runs: this is the failsafe the services' robot gets.

#include <algorithm>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "config/config.hpp"
#include "plant/plant.hpp"
#include "plant/plant_params.hpp"
#include "motor_bridge/bridge_config.hpp"
#include "tools/sim/closed_loop.hpp"

namespace cdcr::bridge {
namespace {

/// On the circle (its approach is over by 1 s).
constexpr double kStop_s = 2.0;
/// Issue 14: "the tip moves less than 1 cm" while the failsafe holds the pose.
constexpr double kHoldBound_cm = 1.0;
/// After the ramp, watched this long more (the pose still relaxing at the set point's pace).
constexpr double kSettle_s = 40.0;
/// Speeds are over 1 s (1000 samples): the motion of the pose, not the ~1 Hz sway of the backbone
/// about it (a few mm, docs/feedback.md), which the hold leaves and which dies out slowly.
constexpr std::size_t kWindow = 1000;

struct Motion {
  double hold_cm = 0;            ///< largest distance from the stop point during the hold
  double relax_speed_cmps = 0;   ///< largest tip speed (over kWindow) from the hold's end to the run's
  double task_speed_cmps = 0;    ///< largest speed of the reference before the stop: the task's own
  double relaxed_cm = 0;         ///< distance from the stop point at the run's end
};

Motion failsafe_motion(const std::string& controller, const BridgeParams& params) {
  study::StudyConfig config = study::load_study_config();
  config.study.duration_s = kStop_s + params.failsafe_hold_s + params.failsafe_ramp_s + kSettle_s;
  study::ClosedLoopStudy study(config);
  study::RunSpec spec{controller, "circle", true, study::Feedback::kTruth, 1e-3};
  spec.commands_stop_s = kStop_s;
  spec.bridge = params;
  const study::RunResult r = study.run(spec, true);
  EXPECT_FALSE(r.diverged) << controller;
  Motion m;
  const std::size_t stop = static_cast<std::size_t>(
      std::find_if(r.samples.begin(), r.samples.end(), [](const study::Sample& s) { return s.t_s >= kStop_s; }) -
      r.samples.begin());
  if (stop < kWindow || stop >= r.samples.size()) {
    ADD_FAILURE() << "the run ended before the commands stopped";
    return m;
  }
  const double hold_end_s = kStop_s + params.failsafe_hold_s;
  const Vec3 p_stop = r.samples[stop].p_true_m;
  auto speed_cmps = [&](std::size_t i, auto member) {
    const study::Sample& a = r.samples[i - kWindow];
    const study::Sample& b = r.samples[i];
    return ((b.*member) - (a.*member)).norm() * 100.0 / (b.t_s - a.t_s);
  };
  for (std::size_t i = kWindow; i < stop; ++i)
    m.task_speed_cmps = std::max(m.task_speed_cmps, speed_cmps(i, &study::Sample::p_des_m));
  for (std::size_t i = stop; i < r.samples.size(); ++i) {
    const study::Sample& s = r.samples[i];
    if (s.t_s <= hold_end_s) m.hold_cm = std::max(m.hold_cm, (s.p_true_m - p_stop).norm() * 100.0);
    if (s.t_s > hold_end_s && i >= stop + kWindow)
      m.relax_speed_cmps = std::max(m.relax_speed_cmps, speed_cmps(i, &study::Sample::p_true_m));
    m.relaxed_cm = (s.p_true_m - p_stop).norm() * 100.0;
  }
  EXPECT_GE(r.samples.back().t_s, hold_end_s + params.failsafe_ramp_s) << "the run must cover the hold and the ramp";
  return m;
}

// The deployed failsafe against the one before issue 14's (the last tensions held 0.5 s, then a 2 s
// ramp to the pretension): the spring holds the tip closer, and the robot relaxes slower than the
// task itself moved it. The old one fails the second check (its ramp moved the tip at 13 cm/s).
TEST(Failsafe, CommandsStoppingMidCircleHoldTheTipWithinOneCentimetreThenRelaxItSlowly) {
  const BridgeConfig deployed = config::load_service_config<BridgeConfig>(CDCR_SYSTEM_YAML);
  ASSERT_GT(deployed.logic.failsafe_stiffness_N_per_m, 0.0) << "the deployed failsafe holds the pose";
  BridgeParams old = deployed.logic;
  old.failsafe_stiffness_N_per_m = 0.0;
  old.failsafe_damping_N_s_per_m = 0.0;
  old.failsafe_ramp_s = 2.0;
  for (const char* controller : {"fnitsmc", "pid"}) {
    const Motion now = failsafe_motion(controller, deployed.logic);
    const Motion before = failsafe_motion(controller, old);
    std::printf("[ figures ] %s, commands stop at %.1f s: during the %.1f s hold the tip moved %.3f cm (before: "
                "%.3f cm); then at most %.2f cm/s, tensions ramped over %.0f s (before: %.2f cm/s, over %.0f s), %.1f cm "
                "from the stop at the end; the task's own fastest %.2f cm/s\n",
                controller, kStop_s, deployed.logic.failsafe_hold_s, now.hold_cm, before.hold_cm, now.relax_speed_cmps,
                deployed.logic.failsafe_ramp_s, before.relax_speed_cmps, old.failsafe_ramp_s, now.relaxed_cm,
                now.task_speed_cmps);
    EXPECT_LT(now.hold_cm, kHoldBound_cm) << controller;
    EXPECT_LT(now.hold_cm, before.hold_cm) << controller << ": the spring holds the tip closer than the tensions alone";
    EXPECT_LT(now.relax_speed_cmps, now.task_speed_cmps) << controller << ": the relax is slower than the task";
  }
}

// What the bridge's spread limit leaves the robot (max_tension_spread_N): one cable, or two next to
// each other, that far above the pretension for 7 s under water must not make it diverge. Printed:
// how far it bends, and what twice the limit on one cable does (it diverged when measured).
TEST(Failsafe, TheRobotSurvivesTheBridgesTensionSpreadOnOneOrTwoCables) {
  const BridgeConfig deployed = config::load_service_config<BridgeConfig>(CDCR_SYSTEM_YAML);
  const study::StudyConfig config = study::load_study_config();
  const double pre = deployed.logic.pretension_N, spread = deployed.logic.max_tension_spread_N;
  ASSERT_GT(spread, 0.0);
  const double torque_per_newton = config.plant.motors.spool_radius_m / deployed.logic.motor_efficiency;
  auto hold = [&](int cables, double above_N, double& z_min_m) {
    plant::Plant p(config.plant, 1);
    p.reset();
    Vec4 tension = Vec4::Constant(pre);
    for (int c = 0; c < cables; ++c) tension(c) = pre + above_N;
    z_min_m = 1.0;
    for (int k = 0; k < 8000; ++k) {
      const double ramp = std::min(1.0, k / 1000.0);   // 1 s up, as a rate-limited command would
      p.set_torque_command((Vec4::Constant(pre) + (tension - Vec4::Constant(pre)) * ramp) * torque_per_newton);
      p.step(1e-3);
      if (p.diverged()) return false;
      z_min_m = std::min(z_min_m, p.tip_truth().p_WT_m.z());
    }
    return true;
  };
  for (int cables : {1, 2}) {
    double z_min_m = 0;
    EXPECT_TRUE(hold(cables, spread, z_min_m)) << cables << " cable(s) " << spread << " N above the others";
    double z_twice_m = 0;
    const bool twice = hold(cables, 2 * spread, z_twice_m);
    std::printf("[ figures ] %d cable(s) %.0f N above the others: tip down to z = %.3f m; at %.0f N: %s\n", cables,
                spread, z_min_m, 2 * spread, twice ? "survived" : "diverged");
  }
}

}  // namespace
}  // namespace cdcr::bridge
