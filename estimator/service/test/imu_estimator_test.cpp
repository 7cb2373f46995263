// cdcr-imu-estimator: the service in-process against a fake plant (a real plant::Plant) that plays
// rig/imu_raw and cdcr/motor_state over DDS, cycle by cycle (lockstep), and the executable.
#include "estimator/service/test/estimator_test_rig.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>

#include <gtest/gtest.h>

namespace cdcr::estimation {
namespace {

using namespace test;
using namespace std::chrono_literals;

TEST(ImuEstimatorService, TracksAStillPlantAndFlagsAMissingMotorState) {
  constexpr std::uint32_t kDomain = 21;
  FakeRig rig(kDomain);
  RunningService running(kDomain, ImuEstimatorConfig{});
  ASSERT_TRUE(wait_until([&] { return rig.matched(); }, 5s));
  ASSERT_TRUE(rig.hello(5s));

  constexpr double kPeriod_s = 1e-3;
  constexpr int kCycles = 400;
  constexpr std::uint64_t kDropMotorAt = 300;
  double max_error_m = 0;
  for (std::uint64_t k = 1; k <= kCycles; ++k) {
    rig.publish_imu(k);
    if (k != kDropMotorAt) rig.publish_motor(k);
    msg::TipState got;
    int count = 0;
    // The dropped cycle completes by the service's input timeout (0.05 s), so allow well beyond it.
    ASSERT_TRUE(rig.receive(k, got, count, 2s)) << "cycle " << k;
    EXPECT_EQ(count, 1) << "cycle " << k;
    ASSERT_TRUE(rig.acked(k, 2s)) << "cycle " << k;
    EXPECT_EQ(got.header().origin_stamp_ns(), rig.last_imu_stamp_ns());
    const bool encoder_stale = (got.status_flags() & msg::TIP_ENCODER_STALE) != 0;
    EXPECT_EQ(encoder_stale, k == kDropMotorAt) << "cycle " << k;
    EXPECT_EQ(got.status_flags() & msg::TIP_IMU_STALE, 0u) << "cycle " << k;
    EXPECT_NE(got.status_flags() & msg::TIP_VALID, 0u);
    const TipState truth = rig.plant().tip_truth();
    const Vec3 p = p_of(got);
    max_error_m = std::max(max_error_m, (p - truth.p_WT_m).norm());
    // The covariance is the filter's: symmetric, positive on the diagonal.
    EXPECT_GT(got.cov_pv()[0][0], 0.0);
    EXPECT_DOUBLE_EQ(got.cov_pv()[1][4], got.cov_pv()[4][1]);
    rig.plant().step(kPeriod_s);
  }
  EXPECT_LT(max_error_m, 3e-3);   // "a few mm": the nominal model's error at the rest pose is ~1 mm
  EXPECT_EQ(rig.extra_for(kCycles, 100ms), 0);   // exactly one tip_state per complete cycle
  const ImuEstimatorCounters c = running.service().counters();
  EXPECT_EQ(c.cycles_total, static_cast<std::uint64_t>(kCycles));
  EXPECT_EQ(c.encoder_stale_total, 1u);
  EXPECT_EQ(c.imu_stale_total, 0u);
  std::printf("[estimator] max |p_est - p_true| over %d cycles: %.3f mm\n", kCycles, max_error_m * 1e3);
}

TEST(ImuEstimatorService, ANewerCycleGivesUpOnTheIncompleteOne) {
  constexpr std::uint32_t kDomain = 22;
  FakeRig rig(kDomain);
  // Wall clock: no input timeout, so only the newer cycle can end cycle 2.
  RunningService running(kDomain, ImuEstimatorConfig{}, dds::ClockMode::kWall);
  ASSERT_TRUE(wait_until([&] { return rig.matched(); }, 5s));
  msg::TipState got;
  int count = 0;
  // Wall mode has no hello: cycles until one comes complete (a best-effort imu_raw sample can be
  // lost while the service's reader is still discovering the writer).
  std::uint64_t k = 1;
  for (;; ++k) {
    ASSERT_LT(k, 100u);
    rig.publish_imu(k);
    rig.publish_motor(k);
    // An incomplete cycle k stays pending until cycle k+1 arrives: do not wait long for it (but long
    // enough for a complete one on a loaded machine: a late answer would be taken for a lost one).
    const bool have = rig.receive(k, got, count, 1s);
    rig.plant().step(1e-3);
    if (have && (got.status_flags() & (msg::TIP_ENCODER_STALE | msg::TIP_IMU_STALE)) == 0) break;
  }
  ++k;
  rig.publish_imu(k);        // cycle k without its motor_state ...
  rig.plant().step(1e-3);
  rig.publish_motor(k + 1);  // ... is given up when cycle k+1 starts (no timeout in wall mode)
  ASSERT_TRUE(rig.receive(k, got, count, 2s));
  EXPECT_NE(got.status_flags() & msg::TIP_ENCODER_STALE, 0u);
  EXPECT_EQ(got.status_flags() & msg::TIP_IMU_STALE, 0u);
  rig.publish_imu(k + 1);
  ASSERT_TRUE(rig.receive(k + 1, got, count, 2s));
  EXPECT_EQ(got.status_flags() & (msg::TIP_ENCODER_STALE | msg::TIP_IMU_STALE), 0u);
}

// Source ground_truth over DDS: sim/ground_truth(k) + motor_state(k) -> truth + the configured noise.
TEST(ImuEstimatorService, GroundTruthSourcePublishesTruthWithNoise) {
  constexpr std::uint32_t kDomain = 23;
  dds::Participant peers(kDomain, "cdcr_local", CDCR_QOS_FILE);
  dds::Writer<msg::GroundTruth> truth_w(peers, dds::topics::kGroundTruth);
  dds::Writer<msg::MotorRaw> motor_w(peers, dds::topics::kMotorRaw);
  dds::Reader<msg::TipState> tip_r(peers, dds::topics::kTipState);
  dds::Reader<msg::StepAck> ack_r(peers, dds::topics::kStepAck);
  ImuEstimatorConfig config;
  config.settings.source = ImuEstimatorSettings::Source::kGroundTruth;
  config.settings.truth_position_noise_m = 1e-3;
  // The feedback is the noisy truth itself (collocated feedback would blend in the encoders' tip,
  // which the still cables here put at the rest pose).
  config.feedback.collocated = false;
  RunningService running(kDomain, config);
  ASSERT_TRUE(wait_until([&] { return truth_w.matched_readers() > 0 && motor_w.matched_readers() > 0 &&
                                      tip_r.matched_writers() > 0; }, 5s));
  ASSERT_TRUE(wait_until([&] {   // the hello: the service's readers matched ours
    msg::StepAck a;
    bool hello = false;
    while (ack_r.take(a) == dds::Result::kOk) hello = hello || (a.service_id() == msg::SERVICE_ID_IMU_ESTIMATOR && a.step() == 0);
    return hello;
  }, 5s));
  constexpr int kCycles = 200;
  double sum_sq = 0;
  for (std::uint64_t k = 1; k <= kCycles; ++k) {
    msg::GroundTruth truth;
    truth.header().cycle(k);
    truth.t_s(1e-3 * k);
    truth.p_WT_m() = {0.05, -0.02, 0.28};
    msg::MotorRaw motor;
    motor.header().cycle(k);
    truth_w.write_stamped(truth);
    motor_w.write_stamped(motor);
    msg::TipState got;
    ASSERT_TRUE(wait_until([&] {
      msg::TipState s;
      bool have = false;
      while (tip_r.take(s) == dds::Result::kOk)
        if (s.header().cycle() == k) { got = s; have = true; }
      return have;
    }, 2s)) << k;
    EXPECT_EQ(got.header().origin_stamp_ns(), truth.header().stamp_ns());
    EXPECT_EQ(got.status_flags(), msg::TIP_VALID);
    EXPECT_DOUBLE_EQ(got.cov_pv()[0][0], 1e-6);
    for (int i = 0; i < 3; ++i) sum_sq += std::pow(got.p_WT_m()[i] - truth.p_WT_m()[i], 2);
  }
  const double rms = std::sqrt(sum_sq / (3.0 * kCycles));
  EXPECT_NEAR(rms, 1e-3, 2e-4);   // 600 samples: the std estimate is within ~6 % (1 sigma)
}

// The service over DDS started against a plant held BENT (two cables pulled until it is still):
// TIP_VALID only once the filter settled, then the estimate within a few mm of the truth and no
// correction gated.
TEST(ImuEstimatorService, StartedAgainstABentPlantIsValidOnlyOnceSettled) {
  constexpr std::uint32_t kDomain = 25;
  constexpr double kBend_N = 4.0;   // ~8 cm off rest, where the nominal model is ~8.5 mm off the plant
  FakeRig rig(kDomain);
  rig.plant().set_torque_command(torque_for(rig.plant(), Vec4(kBend_N, kBend_N, FakeRig::kPretension_N, FakeRig::kPretension_N)));
  ASSERT_TRUE(settle(rig.plant(), 1.0)) << "the plant did not come to rest";
  const ImuEstimatorConfig config;
  const ImuEstimatorSettings& set = config.settings;
  RunningService running(kDomain, config);
  const double offset_m = (rig.plant().tip_truth().p_WT_m - Vec3(0, 0, model::NominalParams{}.rest_length_m)).norm();
  ASSERT_GT(offset_m, 5 * set.join_offset_m) << "not bent enough to test a start inside a running system";
  ASSERT_TRUE(wait_until([&] { return rig.matched(); }, 5s));
  ASSERT_TRUE(rig.hello(5s));

  const std::uint64_t kCycles = set.settle_window_corrections + 3 * set.settle_nis_count + 300;
  const model::NominalModel nominal{model::NominalParams{}};
  std::uint64_t first_valid = 0, invalid_after = 0, rejected_after = 0;
  double max_error_after_m = 0, error_first_m = 0, max_model_error_m = 0;
  for (std::uint64_t k = 1; k <= kCycles; ++k) {
    rig.publish_imu(k);
    rig.publish_motor(k);
    msg::TipState got;
    int count = 0;
    ASSERT_TRUE(rig.receive(k, got, count, 2s)) << "cycle " << k;
    ASSERT_TRUE(rig.acked(k, 2s)) << "cycle " << k;
    const Vec3 truth_m = rig.plant().tip_truth().p_WT_m;
    const double error_m = (p_of(got) - truth_m).norm();
    if (k == 1) error_first_m = error_m;
    const bool valid = (got.status_flags() & msg::TIP_VALID) != 0;
    if (valid && first_valid == 0) first_valid = k;
    if (first_valid != 0) {
      invalid_after += valid ? 0 : 1;
      rejected_after += (got.status_flags() & msg::TIP_REJECTED_UPDATE) != 0 ? 1 : 0;
      max_error_after_m = std::max(max_error_after_m, error_m);
      // What the cable lengths alone say, through the same nominal model: its error against the
      // real plant is the floor for any estimate from them.
      const Vec4 l(rig.last_motor().cable_length_m().data());
      const Vec3 cable_tip_m = nominal.tip_position(nominal.configuration_from_cable_lengths(l));
      max_model_error_m = std::max(max_model_error_m, (cable_tip_m - truth_m).norm());
    }
    rig.plant().step(1e-3);
  }
  const ImuEstimatorCounters c = running.service().counters();
  std::printf("[estimator] bent start: tip %.1f mm off rest; error at cycle 1 %.2f mm; valid from cycle %llu; max "
              "error after %.2f mm (the cable lengths' tip: %.2f mm)\n",
              offset_m * 1e3, error_first_m * 1e3, static_cast<unsigned long long>(first_valid),
              max_error_after_m * 1e3, max_model_error_m * 1e3);
  ASSERT_NE(first_valid, 0u) << "never valid";
  EXPECT_GE(first_valid, set.settle_window_corrections);
  EXPECT_LE(first_valid, set.settle_window_corrections + 3 * set.settle_nis_count);
  EXPECT_EQ(invalid_after, 0u);
  EXPECT_EQ(rejected_after, 0u);
  EXPECT_LT(max_error_after_m, max_model_error_m + 1.5e-3);   // no worse than the model allows ...
  EXPECT_LT(max_error_after_m, 1e-2);                         // ... and within a centimetre
  EXPECT_EQ(c.joined_running_total, 1u);
  EXPECT_EQ(c.join_velocity_inits_total, 1u);
  EXPECT_EQ(c.settled_total, 1u);
  EXPECT_EQ(c.settling_cycles_total, first_valid - 1);
  EXPECT_EQ(c.corrections_rejected_total, 0u);
}

TEST(ImuEstimatorService, ExecutableRunsInLockstepAndStopsCleanlyOnSigint) {
  constexpr std::uint32_t kDomain = 24;
  FakeRig rig(kDomain);
  cdcr::test::ChildProcess child({CDCR_ESTIMATOR_EXE, "--domain", std::to_string(kDomain), "--qos", CDCR_QOS_FILE,
                                  "--clock", "lockstep", "--config", CDCR_SERVICE_CONFIG, "--log-level", "warn"});
  ASSERT_TRUE(child.started());
  ASSERT_TRUE(rig.hello(10s));
  for (std::uint64_t k = 1; k <= 50; ++k) {
    rig.publish_imu(k);
    rig.publish_motor(k);
    msg::TipState got;
    int count = 0;
    ASSERT_TRUE(rig.receive(k, got, count, 2s)) << k;
    ASSERT_TRUE(rig.acked(k, 2s)) << k;
    EXPECT_EQ(got.status_flags(), msg::TIP_VALID) << k;
    rig.plant().step(1e-3);
  }
  EXPECT_EQ(child.stop(SIGINT, 5s), std::optional<int>(cdcr::exit_code::kOk));
}

}  // namespace
}  // namespace cdcr::estimation
