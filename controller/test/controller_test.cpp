// Lifecycle: bumpless handover between every ordered pair of algorithms, invalid input keeps the last
// good tensions without changing state, unreachable feedback, update before activate.

#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "controller/algorithms.hpp"
#include "test_support.hpp"

namespace cdcr::control::test {
namespace {

const model::NominalModel& nominal() {
  static const model::NominalModel m{model::NominalParams{}};
  return m;
}

/// Runs A on the ideal plant for 1.5 s (a constant disturbance so that A's integral/weights are not
/// trivial), then activates B with A's export at the next cycle. Returns |T0_B(t0) - T0_A(t0 - dt)|.
/// The steps are also given as the commanded tip acceleration they stand for, 100 |I_hat^-1 dT0| cm/s^2.
double handover_jump(std::string_view a_name, std::string_view b_name, double& next_step_N, double& next_step_cmps2,
                     double& cold_jump_N, double& cold_jump_cmps2) {
  auto a = configured(a_name, nominal());
  auto b = configured(b_name, nominal());
  Vec3 q0;
  const ReferenceSample r0 = circle(0.0);
  EXPECT_TRUE(nominal().configuration_from_tip(r0.p_m + Vec3(0.003, -0.002, 0.001), q0));
  IdealPlant plant(nominal(), q0);
  // (0.01, 0.02 sin t, -0.01) N was sized for I_hat ~ 0.034 kg; scaled by the lightest I_hat
  // eigenvalue at the start (~0.4 kg with the motors' reflected inertia) over 0.034 kg, so that it
  // still drives A's integral and weights as much as before.
  const double scale =
      Eigen::SelfAdjointEigenSolver<Mat3>(nominal().task_dynamics(q0, Vec3::Zero()).I_hat).eigenvalues()(0) / 0.034;
  plant.disturbance_N = [scale](double t) -> Vec3 { return scale * Vec3(0.01, 0.02 * std::sin(t), -0.01); };
  const double dt = 1e-3;
  ControlOutput out_a, out_b;
  auto input = [&](double t) {
    ControlInput in;
    in.t_s = t;
    in.p_WT_m = plant.tip();
    in.v_WT_mps = plant.tip_velocity();
    in.reference = circle(t);
    return in;
  };
  int k = 0;
  for (; k < 1500; ++k) {
    const ControlInput in = input(k * dt);
    if (k == 0) a->activate(in, nullptr);
    a->update(in, dt, out_a);
    plant.step(out_a.tension_N, k * dt, dt);
  }
  const ControllerState exported = a->export_state();
  EXPECT_TRUE(exported.valid);
  EXPECT_EQ((exported.last_task_force_N - out_a.task_force_N).norm(), 0.0);
  const ControlInput in = input(k * dt);
  b->activate(in, &exported);
  EXPECT_EQ(b->update(in, dt, out_b), UpdateStatus::kOk);
  const double jump = (out_b.task_force_N - out_a.task_force_N).norm();
  // Without the handover the same switch jumps: the check above can fail.
  auto cold = configured(b_name, nominal());
  cold->activate(in, nullptr);
  ControlOutput out_cold;
  cold->update(in, dt, out_cold);
  cold_jump_N = (out_cold.task_force_N - out_a.task_force_N).norm();
  const auto I_hat = nominal().task_dynamics(plant.q(), Vec3::Zero()).I_hat;
  cold_jump_cmps2 = 100.0 * I_hat.llt().solve(out_cold.task_force_N - out_a.task_force_N).norm();
  // One more cycle: B continues smoothly (no kick right after the switch).
  plant.step(out_b.tension_N, k * dt, dt);
  const ControlInput in2 = input((k + 1) * dt);
  ControlOutput out_b2;
  b->update(in2, dt, out_b2);
  next_step_N = (out_b2.task_force_N - out_b.task_force_N).norm();
  // The same step as the change of commanded acceleration it stands for, cm/s^2 (T0 = I_hat a_cmd + ...).
  next_step_cmps2 = 100.0 * I_hat.llt().solve(out_b2.task_force_N - out_b.task_force_N).norm();
  return jump;
}

TEST(ControllerLifecycle, HandoverIsBumplessForEveryOrderedPair) {
  // The step after the switch is judged as a commanded acceleration, not in N: with the motors'
  // reflected inertia I_hat spans ~0.4 .. 32 kg, so the same 1 cm/s^2 is 0.004 N along one direction and
  // 0.3 N along another (the former 0.05 N bound was 150 cm/s^2 on I_hat ~ 0.034 kg). 20 cm/s^2 is just
  // above the largest change a law makes by itself in one cycle, TSMC's sgn(s) flipping on all three
  // axes (2 k_n sqrt(3) = 17 cm/s^2), and well below what a cold start kicks (checked below).
  constexpr double kNextStepLimit_cmps2 = 20.0;
  double max_cold = 0, max_cold_cmps2 = 0;
  for (std::string_view a : kAlgorithms) {
    for (std::string_view b : kAlgorithms) {
      double next = 0, next_a = 0, cold = 0, cold_a = 0;
      const double jump = handover_jump(a, b, next, next_a, cold, cold_a);
      std::printf("[handover] %-12s -> %-12s |T0_B(t0) - T0_A(t0-dt)| = %.2e N, next step %.2e N = %.2f cm/s^2 "
                  "(cold start %.2e N = %.1f cm/s^2)\n",
                  std::string(a).c_str(), std::string(b).c_str(), jump, next, next_a, cold, cold_a);
      max_cold = std::max(max_cold, cold);
      max_cold_cmps2 = std::max(max_cold_cmps2, cold_a);
      EXPECT_LT(jump, 1e-9) << a << " -> " << b;
      EXPECT_LT(next_a, kNextStepLimit_cmps2) << a << " -> " << b;
    }
  }
  EXPECT_GT(max_cold, 1e-3);
  EXPECT_GT(max_cold_cmps2, 2 * kNextStepLimit_cmps2);  // a kick of a cold start's size would fail above
}

TEST(ControllerLifecycle, AnnTakesOverWeights) {
  auto a = configured("ann-fnitsmc", nominal());
  auto b = configured("ann-fnitsmc", nominal());
  ControlInput in;
  in.reference = circle(0.0);
  in.p_WT_m = in.reference.p_m + Vec3(0.003, 0, 0);
  a->activate(in, nullptr);
  ControlOutput out;
  for (int k = 0; k < 200; ++k) a->update(in, 1e-3, out);  // constant error: the weights grow
  const ControllerState s = a->export_state();
  ASSERT_TRUE(s.has_weights);
  ASSERT_GT(s.weights.norm(), 0.0);
  b->activate(in, &s);
  EXPECT_EQ((dynamic_cast<const AnnFnitsmcController&>(*b).weights() - s.weights).norm(), 0.0);
}

TEST(ControllerLifecycle, InvalidInputKeepsLastTensionsAndState) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (std::string_view algo : kAlgorithms) {
    auto c = configured(algo, nominal());
    ControlInput in;
    in.reference = circle(0.0);
    in.p_WT_m = in.reference.p_m + Vec3(0.002, 0.001, 0);
    c->activate(in, nullptr);
    ControlOutput good;
    for (int k = 0; k < 10; ++k) ASSERT_EQ(c->update(in, 1e-3, good), UpdateStatus::kOk);
    const ControllerState before = c->export_state();

    auto expect_held = [&](const ControlInput& bad, double dt) {
      ControlOutput out;
      out.tension_N.setConstant(-1.0);
      EXPECT_EQ(c->update(bad, dt, out), UpdateStatus::kInvalidInput) << algo;
      EXPECT_EQ(out.status, UpdateStatus::kInvalidInput);
      EXPECT_EQ((out.tension_N - good.tension_N).norm(), 0.0) << algo;
    };
    ControlInput bad = in;
    bad.p_WT_m.x() = nan;
    expect_held(bad, 1e-3);
    bad = in;
    bad.v_WT_mps.z() = inf;
    expect_held(bad, 1e-3);
    bad = in;
    bad.reference.a_mps2.y() = nan;
    expect_held(bad, 1e-3);
    expect_held(in, 0.0);
    expect_held(in, -1e-3);
    expect_held(in, nan);

    const ControllerState after = c->export_state();
    EXPECT_EQ((after.integral_cmps - before.integral_cmps).norm(), 0.0) << algo;
    EXPECT_EQ((after.weights - before.weights).norm(), 0.0) << algo;
    // The next good cycle is the one the bad cycles never happened for: identical to a twin that saw
    // only the 11 good cycles. (Comparing with `good` instead, as before, measured one cycle of genuine
    // integral/weight progress, I_hat * delta a_cmd, which grew with I_hat, now ~9 .. 600x heavier.)
    auto twin = configured(algo, nominal());
    twin->activate(in, nullptr);
    ControlOutput twin_out;
    for (int k = 0; k < 11; ++k) ASSERT_EQ(twin->update(in, 1e-3, twin_out), UpdateStatus::kOk);
    ControlOutput next;
    EXPECT_EQ(c->update(in, 1e-3, next), UpdateStatus::kOk);
    EXPECT_LT((next.task_force_N - twin_out.task_force_N).norm(), 1e-12) << algo;
    EXPECT_LT((next.tension_N - twin_out.tension_N).norm(), 1e-12) << algo;
    // and it does differ from a twin that ran one cycle more (the check above can fail).
    ASSERT_EQ(twin->update(in, 1e-3, twin_out), UpdateStatus::kOk);
    if (algo != "tsmc") {  // TSMC has no state that a constant input advances
      EXPECT_GT((next.task_force_N - twin_out.task_force_N).norm(), 1e-6) << algo;
    }
  }
}

TEST(ControllerLifecycle, UnreachableAndNotActive) {
  auto c = configured("fnitsmc", nominal());
  ControlInput in;
  in.reference = circle(0.0);
  in.p_WT_m = in.reference.p_m;
  ControlOutput out;
  EXPECT_EQ(c->update(in, 1e-3, out), UpdateStatus::kNotActive);
  EXPECT_TRUE((out.tension_N.array() == AllocationParams{}.pretension_N).all());
  EXPECT_FALSE(c->export_state().valid);
  c->activate(in, nullptr);
  ASSERT_EQ(c->update(in, 1e-3, out), UpdateStatus::kOk);
  EXPECT_NEAR(out.sliding_surface_cmps.norm(), 0.0, 1e-12);  // s(t0) = 0 without a handover
  const Vec4 good = out.tension_N;
  ControlInput far = in;
  far.p_WT_m = Vec3(0.0, 0.0, 0.0);  // at the base: outside the chart
  EXPECT_EQ(c->update(far, 1e-3, out), UpdateStatus::kUnreachable);
  EXPECT_EQ((out.tension_N - good).norm(), 0.0);
  c->deactivate();
  EXPECT_EQ(c->update(in, 1e-3, out), UpdateStatus::kNotActive);
  EXPECT_EQ(to_string(UpdateStatus::kTensionSaturated), "tension_saturated");
}

}  // namespace
}  // namespace cdcr::control::test
