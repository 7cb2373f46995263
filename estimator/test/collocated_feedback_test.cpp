// The collocated feedback: its fast path against the nominal model (forward kinematics, and the
// velocity against a finite difference), its slow path against the analytic filter responses, its
// refusals, its preset, and that it does not allocate.

#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "config/archive.hpp"
#include "estimator/collocated_feedback.hpp"
#include "estimator/test/param_keys.hpp"
#include "tests/support/malloc_counter.hpp"

namespace cdcr::estimation {
namespace {

const model::NominalModel& nominal() {
  static const model::NominalModel m{model::NominalParams{}};
  return m;
}

const Vec3 kBentQ(0.6, -0.3, 0.28);   // rad, rad, m: about 10 cm from the rest tip

TEST(CollocatedFeedback, FastPathIsTheModelsTipAndItsRate) {
  const CollocatedFeedback fb(CollocatedParams{}, nominal());
  const Vec3 q_dot(0.4, 0.2, -0.01);
  const Vec4 l = nominal().cable_lengths(kBentQ), l_dot = nominal().cable_jacobian() * q_dot;
  Vec3 p, v;
  ASSERT_TRUE(fb.kinematic_tip(l, l_dot, p, v));
  EXPECT_LT((p - nominal().tip_position(kBentQ)).norm(), 1e-12);
  // Independent of the Jacobian: a central difference of the forward kinematics along q_dot.
  const double h = 1e-6;
  const Vec3 v_numeric = (nominal().tip_position(kBentQ + h * q_dot) - nominal().tip_position(kBentQ - h * q_dot)) / (2 * h);
  EXPECT_LT((v - v_numeric).norm(), 1e-8);
  // Motor readings: + winds cable in, so l = L0 - r angle and l_dot = -r speed.
  const double r = nominal().params().spool_radius_m, L0 = nominal().params().rest_length_m;
  const Vec4 angle = (Vec4::Constant(L0) - l) / r, speed = -l_dot / r;
  EXPECT_LT((fb.cable_lengths_m(angle) - l).norm(), 1e-15);
  EXPECT_LT((fb.cable_rates_mps(speed) - l_dot).norm(), 1e-15);
}

TEST(CollocatedFeedback, FirstAbsoluteSetsTheCorrectionThenAFirstOrderLowPassFollows) {
  CollocatedParams params;
  params.correction_time_constant_s = 0.5;
  CollocatedFeedback fb(params, nominal());
  const Vec4 l = nominal().cable_lengths(kBentQ);
  const Vec3 p_kin = nominal().tip_position(kBentQ);
  const Vec3 m0(0.004, -0.002, 0.001), m1(-0.003, 0.005, 0.0);
  Vec3 abs = p_kin + m0;
  ASSERT_EQ(fb.update(l, Vec4::Zero(), &abs, 1e-3), FeedbackStatus::kOk);
  EXPECT_LT((fb.position_m() - abs).norm(), 1e-15);   // no transient at the start
  EXPECT_LT(fb.velocity_mps().norm(), 1e-12);
  // A step of the mismatch: after t the correction is m1 + (m0 - m1) exp(-t / tau).
  abs = p_kin + m1;
  for (int k = 0; k < 500; ++k) fb.update(l, Vec4::Zero(), &abs, 1e-3);
  const Vec3 expected = m1 + (m0 - m1) * std::exp(-0.5 / 0.5);
  EXPECT_LT((fb.correction_m() - expected).norm(), 1e-12);
  // Without absolute measurements the correction is held.
  const Vec3 held = fb.correction_m();
  for (int k = 0; k < 100; ++k) fb.update(l, Vec4::Zero(), nullptr, 1e-3);
  EXPECT_EQ(fb.correction_m(), held);
}

// The spiral's mismatch grows steadily with the bend: a first-order correction lags it by rate x tau,
// the second-order one (a ramp state) not at all.
TEST(CollocatedFeedback, SecondOrderFollowsARampingMismatchWithoutLag) {
  const Vec4 l = nominal().cable_lengths(kBentQ);
  const Vec3 p_kin = nominal().tip_position(kBentQ);
  const Vec3 rate_mps(0.002, -0.001, 0.0);
  double lag[2] = {0, 0};
  for (int order = 1; order <= 2; ++order) {
    CollocatedParams params;
    params.correction_order = order;
    CollocatedFeedback fb(params, nominal());
    Vec3 mismatch = Vec3::Zero();
    for (int k = 0; k <= 10000; ++k) {   // 10 s = 20 tau
      mismatch = rate_mps * (k * 1e-3);
      const Vec3 abs = p_kin + mismatch;
      fb.update(l, Vec4::Zero(), &abs, 1e-3);
    }
    lag[order - 1] = (mismatch - fb.correction_m()).norm();
  }
  EXPECT_NEAR(lag[0], rate_mps.norm() * 0.5, 0.02 * rate_mps.norm() * 0.5);
  // What is left is the one sample the update trails the ramp by (rate x dt = 2.2 um), against 1.1 mm.
  EXPECT_LT(lag[1], 1.5 * rate_mps.norm() * 1e-3);
}

TEST(CollocatedFeedback, RefusesWhatNoRobotGives) {
  CollocatedFeedback fb(CollocatedParams{}, nominal());
  const Vec4 l = nominal().cable_lengths(kBentQ);
  const Vec3 far = nominal().tip_position(kBentQ) + Vec3(0.0, 0.0, 0.031);   // beyond max_mismatch_m = 3 cm
  EXPECT_EQ(fb.update(l, Vec4::Zero(), &far, 1e-3), FeedbackStatus::kMismatchRefused);
  EXPECT_EQ(fb.refused_count(), 1u);
  EXPECT_FALSE(fb.has_correction());
  EXPECT_TRUE(fb.has_fast_path());
  const Vec3 nan = Vec3::Constant(std::nan(""));
  EXPECT_EQ(fb.update(l, Vec4::Zero(), &nan, 1e-3), FeedbackStatus::kMismatchRefused);
  const Vec3 before = fb.position_m();
  EXPECT_EQ(fb.update(Vec4::Zero(), Vec4::Zero(), nullptr, 1e-3), FeedbackStatus::kInvalidInput);
  EXPECT_EQ(fb.update(l, Vec4::Constant(std::nan("")), nullptr, 1e-3), FeedbackStatus::kInvalidInput);
  EXPECT_EQ(fb.update(l, Vec4::Zero(), nullptr, 0.0), FeedbackStatus::kInvalidInput);
  EXPECT_EQ(fb.invalid_count(), 3u);
  EXPECT_EQ(fb.position_m(), before);
}

// A sample time from outside (a forged motor_state, a clock jump) gives any dt: the correction moves
// no further than a step of the mismatch allows: the first order not past it, the second order (zero
// at -omega / 2) by at most its step overshoot e^-2 = 13.5 %.
TEST(CollocatedFeedback, AHugeTimeStepDoesNotThrowTheCorrectionPastTheMismatch) {
  const Vec4 l = nominal().cable_lengths(kBentQ);
  const Vec3 p_kin = nominal().tip_position(kBentQ);
  for (int order = 1; order <= 2; ++order) {
    CollocatedParams params;
    params.correction_order = order;
    CollocatedFeedback fb(params, nominal());
    Vec3 abs = p_kin;
    fb.update(l, Vec4::Zero(), &abs, 1e-3);   // correction 0
    abs = p_kin + Vec3(0.01, 0.0, 0.0);
    for (int k = 0; k < 20; ++k) {
      fb.update(l, Vec4::Zero(), &abs, 1e9);
      EXPECT_TRUE(fb.correction_m().allFinite()) << "order " << order;
      EXPECT_LE(fb.correction_m().norm(), (order == 1 ? 1.0 : 1.0 + std::exp(-2.0)) * 0.01 + 1e-4)
          << "order " << order << ", update " << k;
      EXPECT_LT(fb.velocity_mps().norm(), 1.0) << "order " << order;
    }
  }
}

TEST(CollocatedFeedback, TipFromOrientationInvertsTheConstantCurvatureTip) {
  // The tip frame of an arc bent by theta in the plane at phi: R = Rz(phi) Ry(theta) Rz(-phi).
  const double theta = std::hypot(kBentQ.x(), kBentQ.y()), phi = std::atan2(kBentQ.y(), kBentQ.x());
  const Quat q_WB = Quat(Eigen::AngleAxisd(phi, Vec3::UnitZ())) * Quat(Eigen::AngleAxisd(theta, Vec3::UnitY())) *
                    Quat(Eigen::AngleAxisd(-phi + 0.7, Vec3::UnitZ()));   // + a twist, which must not matter
  Vec3 p;
  ASSERT_TRUE(tip_from_orientation(nominal(), q_WB, kBentQ.z(), p));
  EXPECT_LT((p - nominal().tip_position(kBentQ)).norm(), 1e-12);
  EXPECT_FALSE(tip_from_orientation(nominal(), Quat(2.0, 0.0, 0.0, 0.0), 0.28, p));
  EXPECT_FALSE(tip_from_orientation(nominal(), q_WB, -0.1, p));
  // The same from the cable lengths (their arc length is the configuration's L).
  Vec3 p_lengths;
  ASSERT_TRUE(tip_from_orientation(nominal(), q_WB, nominal().cable_lengths(kBentQ), p_lengths));
  EXPECT_LT((p_lengths - nominal().tip_position(kBentQ)).norm(), 1e-12);
  EXPECT_FALSE(tip_from_orientation(nominal(), q_WB, Vec4::Constant(std::nan("")), p_lengths));
}

// The absolute tip of each source, against tip_from_orientation and the EKF's position computed apart.
TEST(CollocatedFeedback, AbsoluteTipIsTheChosenSourceOrTheWeightedMeanOfBoth) {
  const double theta = std::hypot(kBentQ.x(), kBentQ.y()), phi = std::atan2(kBentQ.y(), kBentQ.x());
  const Quat q_WB = Quat(Eigen::AngleAxisd(phi, Vec3::UnitZ())) * Quat(Eigen::AngleAxisd(theta, Vec3::UnitY())) *
                    Quat(Eigen::AngleAxisd(-phi, Vec3::UnitZ()));
  const Vec4 lengths = nominal().cable_lengths(kBentQ);
  Vec3 p_orientation;
  ASSERT_TRUE(tip_from_orientation(nominal(), q_WB, lengths, p_orientation));
  const Vec3 p_ekf = p_orientation + Vec3(0.004, -0.002, 0.001);
  CollocatedParams params;
  ASSERT_EQ(params.absolute_source, CollocatedParams::AbsoluteSource::kFused);
  params.orientation_weight = 0.25;
  Vec3 p;
  ASSERT_TRUE(absolute_tip(params, nominal(), p_ekf, true, &q_WB, lengths, p));
  EXPECT_LT((p - (0.75 * p_ekf + 0.25 * p_orientation)).norm(), 1e-15);
  // One of the two without a valid value: the other alone; neither: nothing.
  ASSERT_TRUE(absolute_tip(params, nominal(), p_ekf, true, nullptr, lengths, p));
  EXPECT_EQ(p, p_ekf);
  ASSERT_TRUE(absolute_tip(params, nominal(), p_ekf, false, &q_WB, lengths, p));
  EXPECT_EQ(p, p_orientation);
  EXPECT_FALSE(absolute_tip(params, nominal(), p_ekf, false, nullptr, lengths, p));
  // The single sources.
  params.absolute_source = CollocatedParams::AbsoluteSource::kEkf;
  ASSERT_TRUE(absolute_tip(params, nominal(), p_ekf, true, &q_WB, lengths, p));
  EXPECT_EQ(p, p_ekf);
  EXPECT_FALSE(absolute_tip(params, nominal(), p_ekf, false, &q_WB, lengths, p));
  params.absolute_source = CollocatedParams::AbsoluteSource::kOrientation;
  ASSERT_TRUE(absolute_tip(params, nominal(), p_ekf, true, &q_WB, lengths, p));
  EXPECT_EQ(p, p_orientation);
  EXPECT_FALSE(absolute_tip(params, nominal(), p_ekf, true, nullptr, lengths, p));
}

TEST(CollocatedFeedback, ParamsValidateAndParseNamingTheKey) {
  auto error_of = [](const std::string& text) {
    try {
      config::params_from_text<CollocatedParams>(text, "feedback");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of("correction_time_constant_s: 0.001").find("correction_time_constant_s = 0.001"), std::string::npos);
  EXPECT_NE(error_of("correction_order: 3").find("correction_order = 3"), std::string::npos);
  EXPECT_NE(error_of("max_mismatch_m: 5").find("max_mismatch_m = 5"), std::string::npos);
  EXPECT_NE(error_of("absolute_source: gps").find("'gps'"), std::string::npos);
  EXPECT_NE(error_of("orientation_weight: 1.5").find("orientation_weight = 1.5 must be in [0, 1]"), std::string::npos);
  EXPECT_NE(error_of("colocated: true").find("feedback.colocated: unknown key"), std::string::npos);
  EXPECT_NE(error_of("collocated: maybe").find("true or false"), std::string::npos);
  const CollocatedParams p =
      config::params_from_text<CollocatedParams>("collocated: false\nabsolute_source: orientation", "feedback");
  EXPECT_FALSE(p.collocated);
  EXPECT_EQ(p.absolute_source, CollocatedParams::AbsoluteSource::kOrientation);
}

TEST(CollocatedFeedback, PresetSectionIsTheDefaults) {
  const auto path = std::filesystem::path(CDCR_SOURCE_DIR) / "deploy/config/estimator.yaml";
  const config::ConfigFile file = config::ConfigFile::load(path);
  ASSERT_TRUE(file.has("feedback")) << path;
  const config::ConfigSection section = file.section("feedback");
  const CollocatedParams p = config::read_params<CollocatedParams>(section), d;   // and no unknown key
  EXPECT_EQ(p.collocated, d.collocated);
  EXPECT_EQ(p.correction_time_constant_s, d.correction_time_constant_s);
  EXPECT_EQ(p.correction_order, d.correction_order);
  EXPECT_EQ(p.max_mismatch_m, d.max_mismatch_m);
  EXPECT_EQ(p.absolute_source, d.absolute_source);
  EXPECT_EQ(p.orientation_weight, d.orientation_weight);
  for (const std::string& key : test::param_keys<CollocatedParams>())   // every field is in the preset
    EXPECT_TRUE(section.has(key)) << key;
}

TEST(CollocatedFeedback, UpdateDoesNotAllocate) {
  if (!test::malloc_counting_supported()) GTEST_SKIP() << "malloc interposition needs glibc";
  for (int order = 1; order <= 2; ++order) {
    CollocatedParams params;
    params.correction_order = order;
    CollocatedFeedback fb(params, nominal());
    const Vec4 l = nominal().cable_lengths(kBentQ);
    const Vec3 abs = nominal().tip_position(kBentQ) + Vec3(0.001, 0.0, 0.0);
    std::uint64_t allocations = 0;
    {
      test::MallocCounter counter;
      for (int k = 0; k < 100; ++k) fb.update(l, Vec4::Constant(1e-3), k % 2 ? &abs : nullptr, 1e-3);
      Vec3 p;
      (void)tip_from_orientation(nominal(), Quat::Identity(), 0.3, p);
      allocations = counter.count();
    }
    EXPECT_EQ(allocations, 0u) << "order " << order;
  }
}

}  // namespace
}  // namespace cdcr::estimation
