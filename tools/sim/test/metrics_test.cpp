#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "tools/sim/metrics.hpp"

namespace cdcr::study {
namespace {

TEST(Metrics, ConstantErrorHasNoVariance) {
  const std::vector<double> t{0, 1, 2, 3}, e(4, 0.7);
  const TrackingMetrics m = compute_metrics(t, e, {}, 1.0);
  EXPECT_DOUBLE_EQ(m.mean_abs_error_cm, 0.7);
  EXPECT_DOUBLE_EQ(m.peak_error_cm, 0.7);
  EXPECT_DOUBLE_EQ(m.rms_error_cm, 0.7);
  EXPECT_NEAR(m.variance_cm2, 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(m.convergence_time_s, 0.0);  // inside the band from the start
}

TEST(Metrics, RampMatchesContinuousMoments) {
  // e(t) = t on [0, 1]: mean 1/2, mean square 1/3, variance 1/12 (the sampled sums converge as 1/n).
  const int n = 100001;
  std::vector<double> t(n), e(n);
  for (int k = 0; k < n; ++k) t[k] = e[k] = static_cast<double>(k) / (n - 1);
  const TrackingMetrics m = compute_metrics(t, e, {}, 2.0);
  EXPECT_NEAR(m.mean_abs_error_cm, 0.5, 1e-9);
  EXPECT_NEAR(m.rms_error_cm, std::sqrt(1.0 / 3.0), 1e-5);
  EXPECT_NEAR(m.variance_cm2, 1.0 / 12.0, 1e-5);
  EXPECT_DOUBLE_EQ(m.peak_error_cm, 1.0);
}

TEST(Metrics, ConvergenceIsTheLastExitFromTheBand) {
  const std::vector<double> t{0, 1, 2, 3, 4, 5}, e{3, 0.1, 2, 0.1, 0.1, 0.1};
  EXPECT_DOUBLE_EQ(compute_metrics(t, e, {}, 0.5).convergence_time_s, 3.0);
  const std::vector<double> never{0.1, 0.1, 0.1, 0.1, 0.1, 0.9};
  EXPECT_TRUE(std::isnan(compute_metrics(t, never, {}, 0.5).convergence_time_s));
}

TEST(Metrics, TotalVariationSumsAbsoluteChanges) {
  const std::vector<Vec4> u{Vec4(1, 2, 3, 4), Vec4(2, 2, 1, 4), Vec4(2, 5, 1, 3)};
  const std::vector<double> t{0}, e{0};
  // |1| + |0| + |-2| + |0|, then |0| + |3| + |0| + |-1|.
  EXPECT_DOUBLE_EQ(compute_metrics(t, e, u, 1).control_tv_N, (1 + 2) + (3 + 1));
}

}  // namespace
}  // namespace cdcr::study

namespace cdcr::study {
namespace {

// After the band is first reached the error may leave it again: the mean and peak from then on say
// by how much; the start error is the first sample's.
TEST(Metrics, AfterTheBandIsFirstReachedAndTheStartError) {
  const std::vector<double> t{0, 1, 2, 3, 4}, e{2.0, 0.4, 0.8, 0.2, 0.3};
  const TrackingMetrics m = compute_metrics(t, e, {}, 0.5);
  EXPECT_DOUBLE_EQ(m.start_error_cm, 2.0);
  EXPECT_DOUBLE_EQ(m.band_reached_s, 1.0);
  EXPECT_DOUBLE_EQ(m.converged_mean_error_cm, (0.4 + 0.8 + 0.2 + 0.3) / 4);
  EXPECT_DOUBLE_EQ(m.converged_peak_error_cm, 0.8);
  EXPECT_DOUBLE_EQ(m.convergence_time_s, 3.0);  // the last exit: another definition
  const TrackingMetrics never = compute_metrics(t, std::vector<double>(5, 1.0), {}, 0.5);
  EXPECT_TRUE(std::isnan(never.band_reached_s));
  EXPECT_TRUE(std::isnan(never.converged_mean_error_cm));
  EXPECT_TRUE(std::isnan(never.converged_peak_error_cm));
}

}  // namespace
}  // namespace cdcr::study
