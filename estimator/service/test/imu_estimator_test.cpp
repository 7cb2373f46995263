// cdcr-imu-estimator: the service in-process against a fake plant (a real plant::Plant) that plays
// rig/imu_raw and cdcr/motor_state over DDS, cycle by cycle (lockstep).

#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "services/test/child_process.hpp"
#include "estimator/service/imu_estimator.hpp"
#include "plant/plant.hpp"
#include "plant/plant_params.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::estimation {
namespace {

using namespace std::chrono_literals;

template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(1ms);
  }
  return pred();
}

dds::NodeOptions options_for(std::uint32_t domain, dds::ClockMode clock) {
  dds::NodeOptions o;
  o.domain_id = domain;
  o.qos_file = CDCR_QOS_FILE;
  o.clock = clock;
  return o;
}

// The peers: a real plant held still at pretension, and the bridge's cable-length conversion.
class FakeRig {
 public:
  explicit FakeRig(std::uint32_t domain)
      : participant_(domain, "cdcr_local", CDCR_QOS_FILE),
        imu_(participant_, dds::topics::kImuRaw),
        motor_(participant_, dds::topics::kMotorState),
        tip_(participant_, dds::topics::kTipState),
        ack_(participant_, dds::topics::kStepAck),
        plant_(plant::PlantParams{}, 7) {
    plant_.reset();
    const double torque = kPretension_N * plant_.params().motors.spool_radius_m / 0.9;
    plant_.set_torque_command(Vec4::Constant(torque));
  }

  bool matched() const {
    return imu_.matched_readers() > 0 && motor_.matched_readers() > 0 && tip_.matched_writers() > 0;
  }
  /// Lockstep: the service's hello (step 0), sent once its readers have matched writers: from then
  /// on a best-effort imu_raw sample is not lost to discovery (what the plant waits for, too).
  bool hello(std::chrono::milliseconds timeout) { return acked(0, timeout); }

  void publish_imu(std::uint64_t k) {
    const ImuSample s = plant_.read_imu();
    msg::ImuRaw m;
    m.header().cycle(k);
    m.t_s(s.t_s);
    for (int i = 0; i < 3; ++i) {
      m.specific_force_B_mps2()[i] = s.specific_force_B_mps2(i);
      m.rate_of_turn_B_radps()[i] = s.rate_of_turn_B_radps(i);
    }
    m.q_WB() = {s.q_WB.w(), s.q_WB.x(), s.q_WB.y(), s.q_WB.z()};
    m.counter(s.counter);
    imu_.write_stamped(m);
    last_imu_stamp_ns_ = m.header().stamp_ns();
  }
  void publish_motor(std::uint64_t k) {
    const MotorReading r = plant_.read_motors();
    msg::MotorState m;
    m.header().cycle(k);
    m.t_s(r.t_s);
    const double spool = EkfParams{}.spool_radius_m, rest = model::NominalParams{}.rest_length_m;
    for (int i = 0; i < 4; ++i) {
      m.angle_rad()[i] = r.angle_rad(i);
      m.cable_length_m()[i] = rest - spool * r.angle_rad(i);
    }
    motor_.write_stamped(m);
  }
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
  dds::Writer<msg::MotorState> motor_;
  dds::Reader<msg::TipState> tip_;
  dds::Reader<msg::StepAck> ack_;
  plant::Plant plant_;
  std::uint64_t last_imu_stamp_ns_ = 0;
  std::uint64_t last_acked_ = std::numeric_limits<std::uint64_t>::max();
};

class RunningService {
 public:
  RunningService(std::uint32_t domain, const ImuEstimatorConfig& config,
                 dds::ClockMode clock = dds::ClockMode::kLockstep)
      : service_(options_for(domain, clock), config), thread_([this] { code_ = service_.run(); }) {}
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
    const Vec3 p(got.p_WT_m()[0], got.p_WT_m()[1], got.p_WT_m()[2]);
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
    // An incomplete cycle k stays pending until cycle k+1 arrives: do not wait long for it.
    const bool have = rig.receive(k, got, count, 200ms);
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
  dds::Writer<msg::MotorState> motor_w(peers, dds::topics::kMotorState);
  dds::Reader<msg::TipState> tip_r(peers, dds::topics::kTipState);
  dds::Reader<msg::StepAck> ack_r(peers, dds::topics::kStepAck);
  ImuEstimatorConfig config;
  config.settings.source = ImuEstimatorSettings::Source::kGroundTruth;
  config.settings.truth_position_noise_m = 1e-3;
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
    msg::MotorState motor;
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

// The real executable (flags, config file, signals, exit code) in lockstep with the fake rig.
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
