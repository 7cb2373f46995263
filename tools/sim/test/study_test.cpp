// The acceptance checks on the offline study, run on the real plant with the default
// configuration: under water, 1 kHz, truth feedback, both trajectories.
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "tools/sim/closed_loop.hpp"

namespace cdcr::study {
namespace {

class HeadlineStudy : public ::testing::TestWithParam<std::string> {
 protected:
  static ClosedLoopStudy& study() {
    static ClosedLoopStudy s(load_study_config());
    return s;
  }
};

TEST_P(HeadlineStudy, AnnBeatsFnitsmcBeatsTsmcWithinThePapersBounds) {
  std::map<std::string, RunResult> r;
  for (const char* c : {"tsmc", "fnitsmc", "ann-fnitsmc"})
    r[c] = study().run({c, GetParam(), true, Feedback::kTruth, 1e-3}, false);
  for (const auto& [name, res] : r)
    std::printf("%s %s water 1kHz truth: mean %.4f cm peak %.4f cm rms %.4f cm tv %.1f N, %llu clamps\n",
                GetParam().c_str(), name.c_str(), res.metrics.mean_abs_error_cm, res.metrics.peak_error_cm,
                res.metrics.rms_error_cm, res.metrics.control_tv_N,
                static_cast<unsigned long long>(res.torque_clamps));
  EXPECT_LT(r["ann-fnitsmc"].metrics.mean_abs_error_cm, r["fnitsmc"].metrics.mean_abs_error_cm);
  EXPECT_LT(r["fnitsmc"].metrics.mean_abs_error_cm, r["tsmc"].metrics.mean_abs_error_cm);
  EXPECT_LE(r["ann-fnitsmc"].metrics.mean_abs_error_cm, 0.2);
  EXPECT_LE(r["ann-fnitsmc"].metrics.peak_error_cm, 1.0);
  for (const auto& [name, res] : r) {
    EXPECT_EQ(res.bad_updates, 0u) << name;
    EXPECT_EQ(res.torque_clamps, 0u) << name;  // within the 6 N m limit
  }
}

TEST_P(HeadlineStudy, EstimateFeedbackReportsTheEkfError) {
  const RunResult r = study().run({"ann-fnitsmc", GetParam(), true, Feedback::kEstimate, 1e-3}, false);
  std::printf("%s ann-fnitsmc water 1kHz estimate: tracking mean %.4f cm, EKF mean %.4f cm peak %.4f cm\n",
              GetParam().c_str(), r.metrics.mean_abs_error_cm, r.ekf_mean_error_cm, r.ekf_peak_error_cm);
  EXPECT_GT(r.ekf_mean_error_cm, 0.0);
  EXPECT_TRUE(std::isfinite(r.ekf_peak_error_cm));
  // The EKF's bias is what the true tip is off by: tracking error and EKF error are of one size.
  EXPECT_LT(r.metrics.mean_abs_error_cm, r.ekf_mean_error_cm + 1.0);
}

INSTANTIATE_TEST_SUITE_P(Trajectories, HeadlineStudy, ::testing::Values("circle", "spiral"));

}  // namespace
}  // namespace cdcr::study
