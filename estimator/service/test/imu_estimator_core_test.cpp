// ImuEstimatorCore without DDS: initialisation, settling, the truth source and the configuration, on
// a real plant::Plant's samples.
#include "estimator/service/test/estimator_test_rig.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "config/archive.hpp"

namespace cdcr::estimation {
namespace {

using namespace test;
using namespace std::chrono_literals;

// The estimator reads rig/motor_raw: its conversion gives the cable lengths the bridge's motor_state
// carries (motor_msg above is the bridge's formula, written out), to the last bit.
TEST(ImuEstimatorCore, EncoderStateFromRawIsTheBridgesConversion) {
  plant::Plant plant(plant::PlantParams{}, 3);
  plant.reset();
  plant.set_torque_command(Vec4(0.05, 0.01, 0.03, 0.02));
  for (int i = 0; i < 300; ++i) plant.step(1e-3);
  msg::MotorRaw raw = raw_msg(plant, 301);
  raw.header().stamp_ns(123456789);
  raw.drive_fault_flags(msg::MOTOR_DRIVE_FAULT);
  msg::MotorState got;
  encoder_state_from_raw(raw, model::NominalParams{}.rest_length_m, EkfParams{}.spool_radius_m, got);
  const msg::MotorState bridge = motor_msg(plant, 301);
  EXPECT_EQ(got.header().cycle(), 301u);
  EXPECT_EQ(got.header().origin_stamp_ns(), 123456789u);
  EXPECT_EQ(got.t_s(), bridge.t_s());
  EXPECT_EQ(got.fault_flags(), msg::MOTOR_DRIVE_FAULT);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NE(raw.angle_rad()[i], 0.0) << i;   // the cables moved: the conversion is exercised
    EXPECT_EQ(got.cable_length_m()[i], bridge.cable_length_m()[i]) << i;
    EXPECT_EQ(got.speed_radps()[i], raw.speed_radps()[i]) << i;
  }
}

TEST(ImuEstimatorCore, StartsAtTheNominalRestTipAndFlagsMissingInputs) {
  ImuEstimatorCore core{ImuEstimatorConfig{}};
  const model::NominalParams nominal;
  EXPECT_NEAR((core.ekf().position_m() - Vec3(0, 0, nominal.rest_length_m)).norm(), 0.0, 1e-12);
  msg::TipState out;
  msg::MotorState motor;
  for (int i = 0; i < 4; ++i) motor.cable_length_m()[i] = nominal.rest_length_m;
  core.compute_ekf(1, nullptr, &motor, out);
  EXPECT_EQ(out.status_flags() & msg::TIP_IMU_STALE, msg::TIP_IMU_STALE);
  EXPECT_EQ(out.status_flags() & msg::TIP_ENCODER_STALE, 0u);
  EXPECT_EQ(out.header().cycle(), 1u);
  EXPECT_EQ(core.counters().imu_stale_total, 1u);
}

TEST(ImuEstimatorCore, StartedInABentRobotInitialisesFromTheCableLengths) {
  ImuEstimatorCore core{ImuEstimatorConfig{}};
  const model::NominalModel& m = core.model();
  const Vec3 q(0.6, -0.3, 0.28);   // well bent: the tip is ~10 cm from the rest tip
  const Vec4 l = m.cable_lengths(q);
  msg::MotorState motor;
  for (int i = 0; i < 4; ++i) motor.cable_length_m()[i] = l(i);
  msg::TipState out;
  core.compute_ekf(100, nullptr, &motor, out);
  const Vec3 p(out.p_WT_m()[0], out.p_WT_m()[1], out.p_WT_m()[2]);
  EXPECT_GT((m.tip_position(q) - core.rest_tip_m()).norm(), 0.05);
  EXPECT_LT((p - m.tip_position(q)).norm(), 1e-3);
  EXPECT_EQ(core.counters().joined_running_total, 1u);
  EXPECT_EQ(out.status_flags() & msg::TIP_REJECTED_UPDATE, 0u);
  // A restarted plant: back to the rest pose, and the next first motor state is looked at again.
  core.restart();
  EXPECT_LT((core.ekf().position_m() - core.rest_tip_m()).norm(), 1e-12);
  core.compute_ekf(1, nullptr, &motor, out);
  EXPECT_EQ(core.counters().joined_running_total, 2u);
  // At rest (the plant's start) the brief's rest-pose initialisation stands.
  ImuEstimatorCore fresh{ImuEstimatorConfig{}};
  for (int i = 0; i < 4; ++i) motor.cable_length_m()[i] = m.params().rest_length_m;
  fresh.compute_ekf(1, nullptr, &motor, out);
  EXPECT_EQ(fresh.counters().joined_running_total, 0u);
}

// Before any usable cable lengths the filter only holds its rest-pose guess: a restarted estimator
// whose motor_state does not come must not hand that to the controllers as a valid tip.
TEST(ImuEstimatorCore, NoTipValidBeforeTheFirstUsableMotorState) {
  ImuEstimatorCore core{ImuEstimatorConfig{}};
  plant::Plant plant(plant::PlantParams{}, 3);
  plant.reset();
  msg::TipState out;
  const msg::ImuRaw imu1 = imu_msg(plant, 1);
  core.compute_ekf(1, &imu1, nullptr, out);
  EXPECT_EQ(out.status_flags() & msg::TIP_VALID, 0u);
  EXPECT_NE(out.status_flags() & msg::TIP_ENCODER_STALE, 0u);
  plant.step(1e-3);
  msg::MotorState bad = motor_msg(plant, 2);
  bad.cable_length_m()[1] = std::numeric_limits<double>::quiet_NaN();
  const msg::ImuRaw imu2 = imu_msg(plant, 2);
  core.compute_ekf(2, &imu2, &bad, out);
  EXPECT_EQ(out.status_flags() & msg::TIP_VALID, 0u);
  EXPECT_EQ(core.counters().uninitialised_cycles_total, 2u);
  plant.step(1e-3);
  const msg::ImuRaw imu3 = imu_msg(plant, 3);
  const msg::MotorState good = motor_msg(plant, 3);
  core.compute_ekf(3, &imu3, &good, out);   // at rest: valid at once (no settling)
  EXPECT_NE(out.status_flags() & msg::TIP_VALID, 0u);
  EXPECT_EQ(core.counters().joined_running_total, 0u);
  EXPECT_EQ(core.counters().uninitialised_cycles_total, 2u);
}

// After settling, an estimate that has run away from the cable lengths (here: the lengths jump to a
// tip 5 cm away, a NIS far above rejoin_nis) is not forced back a nudge at a time: the filter starts
// over from the lengths, withholds TIP_VALID while it settles again, then is valid there.
TEST(ImuEstimatorCore, ARunAwayEstimateStartsOverFromTheCableLengths) {
  ImuEstimatorConfig config;
  config.settings.rejoin_nis = 35.0;   // the jump below gives a NIS of ~40, just past the gate (30)
  ImuEstimatorCore core{config};
  const model::NominalModel& m = core.model();
  const Vec3 q_a(0.6, -0.3, 0.28), q_b(0.9, -0.1, 0.28);
  const auto motor_at = [&](const Vec3& q, std::uint64_t k) {
    msg::MotorState motor;
    motor.header().cycle(k);
    motor.t_s(1e-3 * static_cast<double>(k));
    const Vec4 l = m.cable_lengths(q);
    for (int i = 0; i < 4; ++i) motor.cable_length_m()[i] = l(i);
    return motor;
  };
  const auto still_imu = [](std::uint64_t k) {   // at rest, level: gravity only
    msg::ImuRaw imu;
    imu.header().cycle(k);
    imu.t_s(1e-3 * static_cast<double>(k));
    imu.specific_force_B_mps2() = {0.0, 0.0, 9.81};
    imu.q_WB() = {1.0, 0.0, 0.0, 0.0};
    return imu;
  };
  msg::TipState out;
  std::uint64_t k = 1;
  for (; k <= 200; ++k) {
    const msg::MotorState motor = motor_at(q_a, k);
    const msg::ImuRaw imu = still_imu(k);
    core.compute_ekf(k, &imu, &motor, out);
  }
  ASSERT_NE(out.status_flags() & msg::TIP_VALID, 0u);
  ASSERT_EQ(core.counters().settled_total, 1u);
  EXPECT_GT((m.tip_position(q_b) - m.tip_position(q_a)).norm(), 0.04);
  std::uint64_t first_valid_again = 0;
  for (const std::uint64_t jump = k; k < jump + 400; ++k) {
    const msg::MotorState motor = motor_at(q_b, k);
    const msg::ImuRaw imu = still_imu(k);
    core.compute_ekf(k, &imu, &motor, out);
    if (k == jump) {
      EXPECT_NE(out.status_flags() & msg::TIP_REJECTED_UPDATE, 0u);
      EXPECT_EQ(out.status_flags() & msg::TIP_VALID, 0u) << "NIS " << core.ekf().last_nis();
    }
    if (first_valid_again == 0 && (out.status_flags() & msg::TIP_VALID) != 0) first_valid_again = k - jump;
  }
  EXPECT_EQ(core.counters().rejoins_total, 1u);
  EXPECT_EQ(core.counters().settled_total, 2u);
  EXPECT_GE(first_valid_again, config.settings.settle_window_corrections - 1);
  EXPECT_LT((p_of(out) - m.tip_position(q_b)).norm(), 1e-3);
}

TEST(ImuEstimatorCore, GroundTruthSourceAddsSeededNoiseOfTheConfiguredSize) {
  ImuEstimatorConfig config;
  config.settings.source = ImuEstimatorSettings::Source::kGroundTruth;
  config.settings.truth_position_noise_m = 1e-3;
  ImuEstimatorCore a{config}, b{config};
  msg::GroundTruth truth;
  truth.p_WT_m() = {0.01, 0.02, 0.29};
  msg::MotorState motor;
  double sum_sq = 0;
  constexpr int kN = 2000;
  for (int k = 1; k <= kN; ++k) {
    msg::TipState oa, ob;
    a.compute_truth(k, &truth, &motor, oa);
    b.compute_truth(k, &truth, &motor, ob);
    ASSERT_EQ(oa.p_WT_m(), ob.p_WT_m());   // same seed, same noise
    const double e = oa.p_WT_m()[0] - truth.p_WT_m()[0];
    sum_sq += e * e;
  }
  EXPECT_NEAR(std::sqrt(sum_sq / kN), 1e-3, 1e-4);   // 5 sigma of the std estimate for 2000 samples
}

// A restarted estimator in a running system, without DDS: the plant swings (two cables pulled with
// a sinusoidal tension) when the core sees its first sample. It must start at the cable lengths'
// tip, withhold TIP_VALID while it settles (ungated), then be valid, accurate, never gated, and converge
// to an estimator that ran all along.
TEST(ImuEstimatorCore, StartedInAMovingBentRobotSettlesBeforeItIsValid) {
  const ImuEstimatorConfig config;
  const ImuEstimatorSettings& set = config.settings;
  plant::Plant plant(plant::PlantParams{}, 11);
  plant.reset();
  constexpr double kPi = 3.14159265358979;
  constexpr double f_hz = 0.5, mean_N = 5.0, amp_N = 3.0;   // 7 cm off rest at ~20 cm/s when it starts
  // A tension pattern turning round the cables: the tip circles, bent, as on the paper's circle.
  const auto tension_at = [&](double t_s) {
    Vec4 t;
    for (int i = 0; i < 4; ++i) t(i) = mean_N + amp_N * std::cos(2.0 * kPi * f_hz * t_s - i * kPi / 2);
    return t;
  };
  ImuEstimatorCore reference{config};   // runs from the plant's start, as the estimator that was killed
  std::uint64_t k = 1;
  for (; k <= 3000; ++k) {   // 3 s: bent and moving before the restarted estimator starts
    plant.set_torque_command(torque_for(plant, tension_at(plant.time_s())));
    const msg::ImuRaw imu = imu_msg(plant, k);
    const msg::MotorState motor = motor_msg(plant, k);
    msg::TipState out;
    reference.compute_ekf(k, &imu, &motor, out);
    plant.step(1e-3);
  }
  ImuEstimatorCore core{config};
  const double speed_at_start_mps = plant.tip_truth().v_WT_mps.norm();
  const double offset_at_start_m = (plant.tip_truth().p_WT_m - core.rest_tip_m()).norm();
  std::uint64_t first_valid = 0, rejected_after = 0, invalid_after = 0;
  double max_error_after_m = 0, error_at_valid_m = 0, max_reference_error_m = 0, max_model_error_m = 0;
  const model::NominalModel nominal{model::NominalParams{}};
  double max_gap_early_m = 0, max_gap_late_m = 0;
  constexpr int kCycles = 8000;   // 8 s: the second half checks that it has joined the running estimator
  for (int i = 1; i <= kCycles; ++i, ++k) {
    plant.set_torque_command(torque_for(plant, tension_at(plant.time_s())));
    const msg::ImuRaw imu = imu_msg(plant, k);
    const msg::MotorState motor = motor_msg(plant, k);
    msg::TipState out, ref_out;
    core.compute_ekf(k, &imu, &motor, out);
    reference.compute_ekf(k, &imu, &motor, ref_out);
    const double error_m = (p_of(out) - plant.tip_truth().p_WT_m).norm();
    const double ref_error_m = (p_of(ref_out) - plant.tip_truth().p_WT_m).norm();
    const bool valid = (out.status_flags() & msg::TIP_VALID) != 0;
    if (valid && first_valid == 0) {
      first_valid = static_cast<std::uint64_t>(i);
      error_at_valid_m = error_m;
    }
    if (first_valid != 0) {
      invalid_after += valid ? 0 : 1;
      rejected_after += (out.status_flags() & msg::TIP_REJECTED_UPDATE) != 0 ? 1 : 0;
      max_error_after_m = std::max(max_error_after_m, error_m);
      max_reference_error_m = std::max(max_reference_error_m, ref_error_m);
      const Vec4 l(motor.cable_length_m().data());
      const Vec3 cable_tip_m = nominal.tip_position(nominal.configuration_from_cable_lengths(l));
      max_model_error_m = std::max(max_model_error_m, (cable_tip_m - plant.tip_truth().p_WT_m).norm());
      const double gap_m = (p_of(out) - p_of(ref_out)).norm();
      double& max_gap_m = i > kCycles / 2 ? max_gap_late_m : max_gap_early_m;
      max_gap_m = std::max(max_gap_m, gap_m);
    }
    plant.step(1e-3);
  }
  std::printf("[estimator] moving start: tip %.1f mm off rest at %.1f cm/s; valid from correction %llu; error "
              "then %.2f mm, max after %.2f mm (the estimator running from the start: %.2f mm; the cable lengths' "
              "tip: %.2f mm); %llu ungated; from the running estimator max %.2f mm in the first %.0f s, %.2f mm after\n",
              offset_at_start_m * 1e3, speed_at_start_mps * 1e2, static_cast<unsigned long long>(first_valid),
              error_at_valid_m * 1e3, max_error_after_m * 1e3, max_reference_error_m * 1e3, max_model_error_m * 1e3,
              static_cast<unsigned long long>(core.counters().settling_ungated_total), max_gap_early_m * 1e3,
              kCycles / 2 * 1e-3, max_gap_late_m * 1e3);
  ASSERT_GT(offset_at_start_m, 5 * set.join_offset_m);   // the case under test: far from rest ...
  ASSERT_GT(speed_at_start_mps, 0.02);                   // ... and moving
  EXPECT_EQ(core.counters().joined_running_total, 1u);
  ASSERT_NE(first_valid, 0u) << "never settled";
  EXPECT_GE(first_valid, set.settle_window_corrections);
  // Settled promptly: well inside the bridge's 0.5 s failsafe hold.
  EXPECT_LE(first_valid, set.settle_window_corrections + 3 * set.settle_nis_count);
  EXPECT_EQ(core.counters().settled_total, 1u);
  EXPECT_EQ(core.counters().settling_cycles_total, first_valid - 1);
  EXPECT_EQ(invalid_after, 0u);
  EXPECT_EQ(rejected_after, 0u);
  EXPECT_EQ(core.counters().corrections_rejected_total, 0u);
  EXPECT_EQ(core.ekf().gated_count(), 0u);
  // Both estimators carry the nominal model's error in a moving bend (the cable lengths' tip is up to
  // 1 cm off here). The restarted one learns the accelerometer bias afresh, which takes a few seconds
  // of this motion: meanwhile it stays within a few mm of what the cable lengths allow, and then it
  // agrees with the estimator that ran all along.
  EXPECT_LT(max_error_after_m, max_model_error_m + 3e-3);
  EXPECT_LT(max_gap_late_m, 1.5e-3);
}

// The EKF pieces the settling uses: a reset with given sigmas, and a correction without the gate.
TEST(TipEkfSettling, UngatedCorrectionAppliesWhatTheGateRejects) {
  const EkfParams params;
  const model::NominalModel m{model::NominalParams{}};
  TipEkf gated(params, m), ungated(params, m);
  const Vec3 q(0.4, 0.2, 0.29);
  const Vec3 p_true = m.tip_position(q);
  const Vec3 p_off = p_true + Vec3(0.03, 0.0, 0.0);   // 1.5 initial sigmas off: an innovation far past the gate
  for (TipEkf* f : {&gated, &ungated}) f->reset(p_off, Vec3::Zero(), 0.002, 0.05);
  EXPECT_NEAR(gated.covariance()(0, 0), 0.002 * 0.002, 1e-15);
  EXPECT_NEAR(gated.covariance()(3, 3), 0.05 * 0.05, 1e-15);
  EXPECT_NEAR(gated.covariance()(6, 6), params.initial_bias_sigma_mps2 * params.initial_bias_sigma_mps2, 1e-15);
  const Vec4 z = m.cable_lengths(q);
  EXPECT_EQ(gated.correct_cable_lengths(z), CorrectionStatus::kGated);
  EXPECT_GT(gated.last_nis(), params.gate_chi2);
  EXPECT_EQ(ungated.correct_cable_lengths(z, Gate::kOff), CorrectionStatus::kApplied);
  EXPECT_DOUBLE_EQ(ungated.last_nis(), gated.last_nis());   // the same innovation, only the decision differs
  EXPECT_EQ(ungated.gated_count(), 0u);
  EXPECT_EQ(ungated.forced_count(), 0u);
  // One correction moves it towards the lengths (by how much depends on P against R).
  EXPECT_LT((ungated.position_m() - p_true).norm(), (p_off - p_true).norm() - 1e-3);
  EXPECT_EQ(gated.position_m(), p_off);
}

TEST(ImuEstimatorConfig, SettlingKeysAreReadAndRangeChecked) {
  const ImuEstimatorConfig c = ImuEstimatorConfig::from_config(config::ConfigFile::parse(
      "imu_estimator: {settle_window_corrections: 50, settle_nis_count: 7, "
      "join_velocity_sigma_mps: 0.3, join_position_sigma_m: 0.01, join_offset_m: 0.002}",
      "test.yaml"));
  EXPECT_EQ(c.settings.settle_window_corrections, 50u);
  EXPECT_EQ(c.settings.settle_nis_count, 7u);
  EXPECT_DOUBLE_EQ(c.settings.join_velocity_sigma_mps, 0.3);
  EXPECT_DOUBLE_EQ(c.settings.join_position_sigma_m, 0.01);
  EXPECT_DOUBLE_EQ(c.settings.join_offset_m, 0.002);
  for (const char* bad : {"imu_estimator: {settle_window_corrections: 0}", "imu_estimator: {settle_nis_count: 0}",
                          "imu_estimator: {join_velocity_sigma_mps: -1}", "imu_estimator: {join_offset_m: 2}"}) {
    try {
      (void)ImuEstimatorConfig::from_config(config::ConfigFile::parse(bad, "test.yaml"));
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("imu_estimator."), std::string::npos) << e.what();
    }
  }
}

TEST(ImuEstimatorConfig, PrintReadsBackAndErrorsNameFileKeyAndLimit) {
  ImuEstimatorConfig changed;
  changed.settings.source = ImuEstimatorSettings::Source::kGroundTruth;
  changed.settings.seed = 7;
  changed.settings.join_velocity_cycles = 3;
  changed.settings.rejoin_nis = 123.5;
  changed.ekf.gate_chi2 = 40.0;
  changed.ekf.spool_radius_m = changed.model.spool_radius_m = 0.02;   // a rig constant: both, or it drifts
  changed.feedback.absolute_source = CollocatedParams::AbsoluteSource::kEkf;
  changed.model.mass_points = 5;
  const std::string text = changed.print();
  // The rig constant once, under rig:, first; then the four sections.
  EXPECT_EQ(text.rfind("rig:", 0), 0u) << text;
  for (const char* line : {"\n  spool_radius_m: 0.02 ", "\nimu_estimator:", "\n  source: ground_truth\n",
                           "\n  seed: 7 ", "\nestimator:", "\nfeedback:", "\nmodel:"})
    EXPECT_NE(text.find(line), std::string::npos) << line << " not in\n" << text;
  const ImuEstimatorConfig back = ImuEstimatorConfig::from_config(config::ConfigFile::parse(text, "printed"));
  EXPECT_EQ(back.print(), text);
  EXPECT_EQ(back.settings.source, changed.settings.source);
  EXPECT_EQ(back.settings.seed, 7u);
  EXPECT_EQ(back.settings.join_velocity_cycles, 3u);
  EXPECT_EQ(back.settings.rejoin_nis, 123.5);
  EXPECT_EQ(back.ekf.gate_chi2, 40.0);
  EXPECT_EQ(back.ekf.spool_radius_m, 0.02);
  EXPECT_EQ(back.model.spool_radius_m, 0.02);
  EXPECT_EQ(back.feedback.absolute_source, CollocatedParams::AbsoluteSource::kEkf);
  EXPECT_EQ(back.model.mass_points, 5);

  auto error_of = [](const char* file_text) {
    try {
      (void)ImuEstimatorConfig::from_config(config::ConfigFile::parse(file_text, "test.yaml"));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of("imu_estimator: {seed: -1}"),
            "test.yaml: imu_estimator.seed = -1 is outside [0, 9223372036854775807]");
  EXPECT_EQ(error_of("imu_estimator: {settle_window_corrections: -1}"),
            "test.yaml: imu_estimator.settle_window_corrections = -1 is outside [1, 100000]");
  EXPECT_EQ(error_of("imu_estimator: {settle_window_corrections: 50, join_velocity_cycles: 51}"),
            "test.yaml: imu_estimator.join_velocity_cycles = 51 is outside [2, 50]");
  EXPECT_EQ(error_of("imu_estimator: {source: kalman}"),
            "test.yaml: imu_estimator.source = 'kalman' is not one of ekf, ground_truth");
  EXPECT_EQ(error_of("estimator: {gate_chi2: 0}"),
            "test.yaml: estimator.gate_chi2 = 0 must be finite and above the minimum 0");
  EXPECT_NE(error_of("feedback: {colocated: true}").find("test.yaml: feedback.colocated: unknown key"),
            std::string::npos);
  EXPECT_NE(error_of("model: {mass_points: 0}").find("test.yaml: model.mass_points = 0 must be in [1, 64]"),
            std::string::npos);
}

}  // namespace
}  // namespace cdcr::estimation
