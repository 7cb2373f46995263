#include "hardware/imu_driver/imu_driver_logic.hpp"

#include <algorithm>
#include <limits>

#include <Eigen/Geometry>

namespace cdcr::imu_driver {

std::uint32_t imu_flags(const xbus::MtData2Sample& sample) noexcept {
  std::uint32_t flags = 0;
  if (!sample.has(xbus::field::kStatusWord) || (sample.status_word & status::kFilterValid) == 0)
    flags |= msg::IMU_FILTER_INVALID;
  if (sample.has(xbus::field::kStatusWord) && (sample.status_word & status::kClipAccGyr) != 0)
    flags |= msg::IMU_CLIPPING;
  return flags;
}

bool complete(const xbus::MtData2Sample& sample) noexcept {
  using namespace xbus::field;
  return sample.has(kAcceleration) && sample.has(kRateOfTurn) && sample.has(kQuaternion);
}

namespace {
Eigen::Quaterniond quat(const std::array<double, 4>& q) noexcept { return {q[0], q[1], q[2], q[3]}; }
template <class A>
Eigen::Vector3d vec(const A& a) noexcept { return {a[0], a[1], a[2]}; }
}  // namespace

std::uint64_t DeviceClock::host_ns(std::uint32_t ticks, std::uint64_t receive_ns) noexcept {
  constexpr std::int64_t kTickNs = 100'000;   // 10 kHz
  if (!started_) {
    started_ = true;
    device_ns_ = 0;
    previous_min_ns_ = current_min_ns_ = std::numeric_limits<std::int64_t>::max();
    window_start_ns_ = receive_ns;
  } else {
    // Unsigned difference: wraps (every 4.97 days of ticks) come out right.
    device_ns_ += static_cast<std::int64_t>(static_cast<std::uint32_t>(ticks - last_ticks_)) * kTickNs;
  }
  last_ticks_ = ticks;
  const std::int64_t delay_ns = static_cast<std::int64_t>(receive_ns) - device_ns_;
  if (receive_ns - window_start_ns_ >= window_ns_) {
    previous_min_ns_ = current_min_ns_;
    current_min_ns_ = delay_ns;
    window_start_ns_ = receive_ns;
  }
  current_min_ns_ = std::min(current_min_ns_, delay_ns);
  const std::int64_t offset_ns = std::min(previous_min_ns_, current_min_ns_);
  return static_cast<std::uint64_t>(device_ns_ + offset_ns);
}

void fill_imu_raw(const xbus::MtiSample& sample, double t_s, const Mounting& mounting, msg::ImuRaw& out) noexcept {
  const xbus::MtData2Sample& d = sample.data;
  out.t_s(t_s);
  const Eigen::Quaterniond q_BS = quat(mounting.q_BS);
  const Eigen::Vector3d f_B = q_BS * vec(d.acceleration_S_mps2);
  const Eigen::Vector3d w_B = q_BS * vec(d.rate_of_turn_S_radps);
  const Eigen::Quaterniond q_WB = (quat(mounting.q_WE) * quat(d.q_EnuS) * q_BS.conjugate()).normalized();
  for (int i = 0; i < 3; ++i) {
    out.specific_force_B_mps2()[i] = f_B[i];
    out.rate_of_turn_B_radps()[i] = w_B[i];
  }
  out.q_WB({q_WB.w(), q_WB.x(), q_WB.y(), q_WB.z()});
  out.counter(d.packet_counter);
  out.status_flags(imu_flags(d));
}

}  // namespace cdcr::imu_driver
