#pragma once
// What the estimator service's tests share (imu_estimator_test.cpp, imu_estimator_core_test.cpp): a
// real plant::Plant as the rig, its samples as the service's messages, a fake rig that plays them over
// DDS cycle by cycle (lockstep), and the service running on a thread.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>
#include <gtest/gtest.h>
#include "services/test/child_process.hpp"
#include "estimator/service/imu_estimator.hpp"
#include "plant/plant.hpp"
#include "plant/plant_params.hpp"
#include "services/wait_loop.hpp"
#include "services/test/dds_test_support.hpp"

namespace cdcr::estimation::test {

using namespace std::chrono_literals;
using dds::test::wait_until;

inline constexpr double kMotorEfficiency = 0.9;   // tension -> torque as tools/sim/closed_loop.cpp

/// Motor torques holding the given cable tensions on `plant` (tension * spool radius / efficiency).
inline Vec4 torque_for(const plant::Plant& plant, const Vec4& tension_N) {
  return tension_N * plant.params().motors.spool_radius_m / kMotorEfficiency;
}

/// Steps `plant` (1 ms) until its tip is still (speed under 3 mm/s for 100 ms; it creeps slowly), at least min_s;
/// false when that takes more than 20 s of plant time.
inline bool settle(plant::Plant& plant, double min_s) {
  int still_steps = 0;
  for (int i = 0; i < 20000; ++i) {
    plant.step(1e-3);
    still_steps = plant.tip_truth().v_WT_mps.norm() < 3e-3 ? still_steps + 1 : 0;
    if (i * 1e-3 >= min_s && still_steps >= 100) return true;
  }
  return false;
}

inline msg::ImuRaw imu_msg(plant::Plant& plant, std::uint64_t k) {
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
inline msg::MotorState motor_msg(plant::Plant& plant, std::uint64_t k) {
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
inline msg::MotorRaw raw_msg(plant::Plant& plant, std::uint64_t k) {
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

inline Vec3 p_of(const msg::TipState& s) { return vec3(s.p_WT_m()); }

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

}  // namespace cdcr::estimation::test
