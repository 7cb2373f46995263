// Closed loop on an IDEAL plant (the nominal model itself): every algorithm tracks the paper's circle
// and spiral from a small start offset; with a constant disturbance the integral action of FNITSMC
// removes the steady error and ANN-FNITSMC does no worse; a 10-minute run keeps the RBF weights bounded.

#include <cstdio>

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

const Vec3 kStartOffset_m(0.005, 0.0, 0.0);  // 0.5 cm, the paper's runs start near the trajectory

TEST(ClosedLoop, EveryAlgorithmTracksCircleAndSpiral) {
  struct Case {
    const char* name;
    ReferenceSample (*ref)(double);
  };
  for (const Case& tr : {Case{"circle", &circle}, Case{"spiral", &spiral}}) {
    for (std::string_view algo : kAlgorithms) {
      auto ctrl = configured(algo, nominal());
      const RunResult r = run_closed_loop(*ctrl, nominal(), tr.ref, 5.0, 1e-3, kStartOffset_m);
      std::printf("[closed loop 1 kHz] %-7s %-12s mean %.4f cm  max %.4f cm  last-1s %.5f cm  saturated %d\n",
                  tr.name, std::string(algo).c_str(), r.mean_error_cm, r.max_error_cm, r.final_error_cm,
                  r.saturated);
      EXPECT_EQ(r.bad_status, 0) << algo;
      EXPECT_LE(r.max_error_cm, 0.5 + 1e-9) << algo << " on " << tr.name;  // never worse than the start
      // Converging: the mean over 5 s well below the 0.5 cm start, the last second below 0.2 cm (TSMC's
      // weak position term, beta1 = 3 tuned on the physical plant, is the slowest).
      EXPECT_LT(r.mean_error_cm, 0.5 * 0.5) << algo << " on " << tr.name;
      EXPECT_LT(r.final_error_cm, 0.2) << algo << " on " << tr.name;
    }
  }
}

TEST(ClosedLoop, IntegralActionRemovesConstantDisturbance) {
  // 60 .. 90 cm/s^2 on I_hat ~ 0.034 kg was the scale the paper's gains (in cm) can reject. With the
  // motors' reflected inertia I_hat is now anisotropic (on the circle ~0.4 .. 0.7 kg along the light
  // directions, ~32 kg along the backbone), so (0.02, -0.015, 0.03) N is ~12x too weak to exercise the
  // integral. Scaled by the lightest I_hat eigenvalue at the start over the old 0.034 kg: the same
  // acceleration where the robot is lightest. (Not I_hat * a: the heavy direction turns with the circle,
  // and its ~20 N would then land on a light direction.)
  Vec3 q0;
  ASSERT_TRUE(nominal().configuration_from_tip(circle(0.0).p_m + kStartOffset_m, q0));
  const double lightest_kg =
      Eigen::SelfAdjointEigenSolver<Mat3>(nominal().task_dynamics(q0, Vec3::Zero()).I_hat).eigenvalues()(0);
  const Vec3 force_N = (lightest_kg / 0.034) * Vec3(0.02, -0.015, 0.03);
  std::printf("[constant disturbance] lightest I_hat %.3f kg, F = (%.3f, %.3f, %.3f) N\n", lightest_kg, force_N.x(),
              force_N.y(), force_N.z());
  auto disturbance = [force_N](double) { return force_N; };
  double final_cm[4];
  for (int i = 0; i < 4; ++i) {
    auto ctrl = configured(kAlgorithms[i], nominal());
    // 10 s (was 5): with I_hat ~ 0.4 .. 0.7 kg in the light directions the RBF adaptation loop is
    // overdamped, its slow pole ~-0.4 .. -0.25 rad/s (was a double pole at -10 rad/s at 0.034 kg; see
    // RbfParams::eta_f), so T_nn needs longer to settle and stop fighting the integral.
    const RunResult r = run_closed_loop(*ctrl, nominal(), &circle, 10.0, 1e-3, kStartOffset_m, disturbance);
    final_cm[i] = r.final_error_cm;
    std::printf("[constant disturbance] %-12s mean %.4f cm  max %.4f cm  last-1s %.5f cm\n",
                std::string(kAlgorithms[i]).c_str(), r.mean_error_cm, r.max_error_cm, r.final_error_cm);
    EXPECT_EQ(r.bad_status, 0);
  }
  const double tsmc = final_cm[0], fnitsmc = final_cm[1], ann = final_cm[2];
  // TSMC has no integral: a constant F leaves a steady error; FNITSMC's integral removes it.
  EXPECT_LT(fnitsmc, 0.2 * tsmc);
  EXPECT_LT(fnitsmc, 0.05);
  EXPECT_LE(ann, 1.05 * fnitsmc + 1e-3);
}

TEST(ClosedLoop, AnnWeightsStayBoundedOverTenMinutes) {
  // Persistent, oscillating disturbance; a tight bound so that the projection is exercised.
  ControllersParams cfg;
  cfg.ann_fnitsmc.rbf.w_max = 0.005;  // |F_hat| <= 0.013 N, below the disturbance's 0.02 .. 0.03 N
  auto ctrl = configured("ann-fnitsmc", nominal(), cfg);
  const auto& ann = dynamic_cast<const AnnFnitsmcController&>(*ctrl);
  auto disturbance = [](double t) {
    return Vec3(0.02 * std::sin(0.7 * t), 0.015 * std::cos(0.3 * t), 0.015 + 0.015 * std::sin(1.1 * t));
  };
  auto hold = [](double) {
    ReferenceSample s;
    s.p_m << 0.05, 0.03, 0.27;
    return s;
  };
  double max_norm = 0.0, max_late_error_cm = 0.0;
  const double bound = 0.005;
  auto observe = [&](double t, const ControlOutput&) {
    max_norm = std::max(max_norm, ann.weights().norm());
    (void)t;
  };
  const RunResult r = run_closed_loop(*ctrl, nominal(), hold, 600.0, 1e-3, kStartOffset_m, disturbance, 1, observe,
                                     /*fast=*/true);
  max_late_error_cm = r.final_error_cm;
  std::printf("[10 min, oscillating disturbance] max ||W|| %.5f (bound %.5f)  mean %.4f cm  max %.4f cm\n",
              max_norm, bound, r.mean_error_cm, r.max_error_cm);
  EXPECT_EQ(r.bad_status, 0);
  EXPECT_LE(max_norm, bound * (1 + 1e-12));
  EXPECT_GT(max_norm, 0.99 * bound);  // the disturbance does push the weights to the bound
  EXPECT_LT(r.max_error_cm, 1.0);
  EXPECT_LT(max_late_error_cm, 0.1);
}

}  // namespace
}  // namespace cdcr::control::test
