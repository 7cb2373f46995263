#include "hardware/imu_driver/imu_driver_logic.hpp"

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

void fill_imu_raw(const xbus::MtiSample& sample, double t_s, msg::ImuRaw& out) noexcept {
  const xbus::MtData2Sample& d = sample.data;
  out.t_s(t_s);
  for (int i = 0; i < 3; ++i) {
    out.specific_force_B_mps2()[i] = d.acceleration_S_mps2[i];
    out.rate_of_turn_B_radps()[i] = d.rate_of_turn_S_radps[i];
  }
  for (int i = 0; i < 4; ++i) out.q_WB()[i] = d.q_EnuS[i];
  out.counter(d.packet_counter);
  out.status_flags(imu_flags(d));
}

}  // namespace cdcr::imu_driver
