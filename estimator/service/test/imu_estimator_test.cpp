// cdcr-imu-estimator: the service in-process against a fake plant (a real plant::Plant) that plays
// rig/imu_raw and cdcr/motor_state over DDS, cycle by cycle (lockstep).

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "services/test/child_process.hpp"
#include "estimator/service/imu_estimator.hpp"
#include "plant/plant.hpp"
#include "plant/plant_params.hpp"
#include "services/wait_loop.hpp"
#include "services/test/dds_test_support.hpp"

namespace cdcr::estimation {
namespace {

using dds::test::wait_until;

using namespace std::chrono_literals;

constexpr double kMotorEfficiency = 0.9;   // tension -> torque as tools/sim/closed_loop.cpp

/// Motor torques holding the given cable tensions on `plant` (tension * spool radius / efficiency).
Vec4 torque_for(const plant::Plant& plant, const Vec4& tension_N) {
  return tension_N * plant.params().motors.spool_radius_m / kMotorEfficiency;
}

/// Steps `plant` (1 ms) until its tip is still (speed under 3 mm/s for 100 ms; it creeps slowly), at least min_s;
/// false when that takes more than 20 s of plant time.
bool settle(plant::Plant& plant, double min_s) {
  int still_steps = 0;
  for (int i = 0; i < 20000; ++i) {
    plant.step(1e-3);
    still_steps = plant.tip_truth().v_WT_mps.norm() < 3e-3 ? still_steps + 1 : 0;
    if (i * 1e-3 >= min_s && still_steps >= 100) return true;
  }
  return false;
}

msg::ImuRaw imu_msg(plant::Plant& plant, std::uint64_t k) {
  const ImuSample s = plant.read_imu();
  msg::ImuRaw m;
  m.header().cycle(k);
  m.t_s(s.t_s);
  for (int i = 0; i < 3; ++i) {
    m.specific_force_B_mps2()[i] = s.specific_force_B_mps2(i);
    m.rate_of_turn_B_radps()[i] = s.rate_of_turn_B_radps(i);
  }
  m.q_WB() = {s.q_WB.w(), s.q_WB.x(), s.q_WB.y(), s.q_WB.z()};
  m.counter(s.counter);
  return m;
}

/// The bridge's cable-length conversion of the plant's encoders.
msg::MotorState motor_msg(plant::Plant& plant, std::uint64_t k) {
  const MotorReading r = plant.read_motors();
  msg::MotorState m;
  m.header().cycle(k);
  m.t_s(r.t_s);
  const double spool = EkfParams{}.spool_radius_m, rest = model::NominalParams{}.rest_length_m;
  for (int i = 0; i < 4; ++i) {
    m.angle_rad()[i] = r.angle_rad(i);
    m.cable_length_m()[i] = rest - spool * r.angle_rad(i);
  }
  return m;
}

/// What the plant publishes of its encoders (rig/motor_raw), the estimator's input.
msg::MotorRaw raw_msg(plant::Plant& plant, std::uint64_t k) {
  const MotorReading r = plant.read_motors();
  msg::MotorRaw m;
  m.header().cycle(k);
  m.t_s(r.t_s);
  for (int i = 0; i < 4; ++i) {
    m.angle_rad()[i] = r.angle_rad(i);
    m.speed_radps()[i] = r.speed_radps(i);
  }
  return m;
}

Vec3 p_of(const msg::TipState& s) { return Vec3(s.p_WT_m()[0], s.p_WT_m()[1], s.p_WT_m()[2]); }

// The peers: a real plant held still at pretension, and the bridge's cable-length conversion.
class FakeRig {
 public:
  explicit FakeRig(std::uint32_t domain)
      : participant_(domain, "cdcr_local", CDCR_QOS_FILE),
        imu_(participant_, dds::topics::kImuRaw),
        motor_(participant_, dds::topics::kMotorRaw),
        tip_(participant_, dds::topics::kTipState),
        ack_(participant_, dds::topics::kStepAck),
        plant_(plant::PlantParams{}, 7) {
    plant_.reset();
    plant_.set_torque_command(torque_for(plant_, Vec4::Constant(kPretension_N)));
  }

  bool matched() const {
    return imu_.matched_readers() > 0 && motor_.matched_readers() > 0 && tip_.matched_writers() > 0;
  }
  /// Lockstep: the service's hello (step 0), sent once its readers have matched writers: from then
  /// on a best-effort imu_raw sample is not lost to discovery (what the plant waits for, too).
  bool hello(std::chrono::milliseconds timeout) { return acked(0, timeout); }

  void publish_imu(std::uint64_t k) {
    msg::ImuRaw m = imu_msg(plant_, k);
    imu_.write_stamped(m);
    last_imu_stamp_ns_ = m.header().stamp_ns();
  }
  void publish_motor(std::uint64_t k) {
    msg::MotorRaw m = raw_msg(plant_, k);
    motor_.write_stamped(m);
    last_motor_ = motor_msg(plant_, k);
  }
  const msg::MotorState& last_motor() const { return last_motor_; }
  /// Waits for tip_state(k); counts every tip_state sample seen for cycle k.
  bool receive(std::uint64_t k, msg::TipState& got, int& count_for_k, std::chrono::milliseconds timeout) {
    count_for_k = 0;
    bool have = false;
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end && !have) {
      msg::TipState s;
      while (tip_.take(s) == dds::Result::kOk) {
        if (s.header().cycle() == k) {
          ++count_for_k;
          got = s;
          have = true;
        }
      }
      if (!have) std::this_thread::sleep_for(200us);
    }
    return have;
  }
  /// Further tip_state samples of cycle k arriving within `window` (there must be none).
  int extra_for(std::uint64_t k, std::chrono::milliseconds window) {
    int n = 0;
    const auto end = std::chrono::steady_clock::now() + window;
    while (std::chrono::steady_clock::now() < end) {
      msg::TipState s;
      while (tip_.take(s) == dds::Result::kOk) n += s.header().cycle() == k;
      std::this_thread::sleep_for(1ms);
    }
    return n;
  }
  bool acked(std::uint64_t k, std::chrono::milliseconds timeout) {
    return wait_until(
        [&] {
          msg::StepAck a;
          while (ack_.take(a) == dds::Result::kOk)
            if (a.service_id() == msg::SERVICE_ID_IMU_ESTIMATOR) last_acked_ = a.step();
          return last_acked_ == k;
        },
        timeout);
  }
  plant::Plant& plant() { return plant_; }
  std::uint64_t last_imu_stamp_ns() const { return last_imu_stamp_ns_; }

  static constexpr double kPretension_N = 2.0;

 private:
  dds::Participant participant_;
  dds::Writer<msg::ImuRaw> imu_;
  dds::Writer<msg::MotorRaw> motor_;
  dds::Reader<msg::TipState> tip_;
  dds::Reader<msg::StepAck> ack_;
  plant::Plant plant_;
  std::uint64_t last_imu_stamp_ns_ = 0;
  msg::MotorState last_motor_{};
  std::uint64_t last_acked_ = std::numeric_limits<std::uint64_t>::max();
};

class RunningService {
 public:
  RunningService(std::uint32_t domain, const ImuEstimatorConfig& config,
                 dds::ClockMode clock = dds::ClockMode::kLockstep)
      : service_(dds::test::node_options(domain, clock), config), thread_([this] { code_ = service_.run(); }) {}
  ~RunningService() {
    service_.request_stop();
    thread_.join();
  }
  ImuEstimatorService& service() { return service_; }
  int code() const { return code_; }

 private:
  ImuEstimatorService service_;
  int code_ = -1;
  std::thread thread_;
};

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
  const YAML::Node good = YAML::Load("imu_estimator: {settle_window_corrections: 50, settle_nis_count: 7, "
                                     "join_velocity_sigma_mps: 0.3, join_position_sigma_m: 0.01, join_offset_m: 0.002}");
  const ImuEstimatorConfig c = ImuEstimatorConfig::from_yaml(good, "test.yaml");
  EXPECT_EQ(c.settings.settle_window_corrections, 50u);
  EXPECT_EQ(c.settings.settle_nis_count, 7u);
  EXPECT_DOUBLE_EQ(c.settings.join_velocity_sigma_mps, 0.3);
  EXPECT_DOUBLE_EQ(c.settings.join_position_sigma_m, 0.01);
  EXPECT_DOUBLE_EQ(c.settings.join_offset_m, 0.002);
  for (const char* bad : {"imu_estimator: {settle_window_corrections: 0}", "imu_estimator: {settle_nis_count: 0}",
                          "imu_estimator: {join_velocity_sigma_mps: -1}", "imu_estimator: {join_offset_m: 2}"}) {
    try {
      (void)ImuEstimatorConfig::from_yaml(YAML::Load(bad), "test.yaml");
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("imu_estimator."), std::string::npos) << e.what();
    }
  }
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
  EXPECT_EQ(child.stop(SIGINT, 5s), std::optional<int>(dds::exit_code::kOk));
}

}  // namespace
}  // namespace cdcr::estimation
