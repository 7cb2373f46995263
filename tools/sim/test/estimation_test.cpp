// Section 4.1 (Figs. 4-5): RBF network with its error-driven adaptive law vs a BPNN of similar size,
// same inputs, two time-varying signals. Also a unit check of the BPNN.

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "tools/sim/bpnn.hpp"
#include "tools/sim/estimation_study.hpp"

namespace cdcr::study {
namespace {

TEST(Bpnn, TrainingStepIsMinusRateTimesTheNumericGradient) {
  using Net = Bpnn<2, 4, 2>;
  const double rate = 0.1;
  const Net before(rate, 0.8, 7);
  const Eigen::Vector2d x(0.4, -0.9);
  const Eigen::Vector2d target(0.7, -0.3);
  auto loss = [&](const Net& n) { return 0.5 * (target - n.predict(x)).squaredNorm(); };
  Net after = before;
  after.train(x, target);

  // Central differences of the loss in every parameter, against (theta_after - theta_before) / -rate.
  constexpr double h = 1e-6;
  double max_dev = 0.0;
  auto check = [&](auto get) {
    Net plus = before, minus = before;
    auto perturb = [&](Net& n, double d) {
      auto w1 = n.w1();
      auto b1 = n.b1();
      auto w2 = n.w2();
      auto b2 = n.b2();
      get(w1, b1, w2, b2) += d;
      n.set_parameters(w1, b1, w2, b2);
    };
    perturb(plus, h);
    perturb(minus, -h);
    const double numeric = (loss(plus) - loss(minus)) / (2 * h);
    auto w1 = before.w1();
    auto b1 = before.b1();
    auto w2 = before.w2();
    auto b2 = before.b2();
    auto w1a = after.w1();
    auto b1a = after.b1();
    auto w2a = after.w2();
    auto b2a = after.b2();
    const double step = get(w1a, b1a, w2a, b2a) - get(w1, b1, w2, b2);
    max_dev = std::max(max_dev, std::abs(step / -rate - numeric));
  };
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 2; ++j) check([i, j](auto& w1, auto&, auto&, auto&) -> double& { return w1(i, j); });
  for (int i = 0; i < 4; ++i) check([i](auto&, auto& b1, auto&, auto&) -> double& { return b1(i); });
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 4; ++j) check([i, j](auto&, auto&, auto& w2, auto&) -> double& { return w2(i, j); });
  for (int i = 0; i < 2; ++i) check([i](auto&, auto&, auto&, auto& b2) -> double& { return b2(i); });
  EXPECT_LT(max_dev, 1e-8);
}

TEST(EstimationStudy, RbfBandIsNarrowerThanBpnnOnBothSignals) {
  for (StudySignal sig : {StudySignal::kVaryingFrequency, StudySignal::kVaryingAmplitude}) {
    const EstimationStudyResult r = run_estimation_study(sig);
    const char* name = sig == StudySignal::kVaryingFrequency ? "time-varying frequency" : "time-varying amplitude";
    std::printf("[section 4.1] %s: 95%% |error| band  RBF %.4f  BPNN %.4f  (%zu samples)\n", name, r.rbf_band,
                r.bpnn_band, r.t_s.size());
    ASSERT_EQ(r.t_s.size(), r.rbf_estimate.size());
    EXPECT_LT(r.rbf_band, r.bpnn_band) << name;
    EXPECT_LT(r.rbf_band, 0.1) << name;  // signals of amplitude <= 1.5
    // Series are the study's own: the truth is the documented signal.
    EXPECT_DOUBLE_EQ(r.truth[100], study_signal(sig, r.t_s[100]));
    // Not asserted, reported for honesty: the BPNN at its own best rates (of 0.05 .. 5: 0.5 and 1.0).
    for (double rate : {0.5, 1.0}) {
      EstimationStudyParams tuned;
      tuned.bpnn_learning_rate = rate;
      std::printf("[section 4.1] %s: BPNN tuned separately, rate %.1f: band %.4f\n", name, rate,
                  run_estimation_study(sig, tuned).bpnn_band);
    }
  }
}

TEST(EstimationStudy, RejectsBadSettings) {
  EstimationStudyParams p;
  p.warmup_s = p.duration_s;
  EXPECT_THROW(run_estimation_study(StudySignal::kVaryingAmplitude, p), std::invalid_argument);
  p = {};
  p.dt_s = 0.0;
  EXPECT_THROW(run_estimation_study(StudySignal::kVaryingAmplitude, p), std::invalid_argument);
}

}  // namespace
}  // namespace cdcr::study
