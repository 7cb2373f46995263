#pragma once
// Helpers shared by the supervisor core's files (supervisor_core.cpp, _requests, _cycles): not an API.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include <fmt/format.h>

#include "idl/cdcr_msgs.h"
#include "model/types.hpp"

namespace cdcr::supervisor::detail {

inline constexpr double kNsPerS = 1e9;

inline double seconds_between(std::uint64_t earlier_ns, std::uint64_t later_ns) noexcept {
  return later_ns > earlier_ns ? static_cast<double>(later_ns - earlier_ns) / kNsPerS : 0.0;
}


inline std::string_view topic_service_name(std::uint32_t id) noexcept {
  switch (id) {
    case msg::SERVICE_ID_PLANT: return "the plant";
    case msg::SERVICE_ID_MOTOR_BRIDGE: return "the motor bridge";
    case msg::SERVICE_ID_IMU_ESTIMATOR: return "the estimator";
    default: return "a service";
  }
}

inline std::string cm_text(const Vec3& p_m) {
  return fmt::format("({:.2f}, {:.2f}, {:.2f}) cm", p_m.x() * kCmPerM, p_m.y() * kCmPerM, p_m.z() * kCmPerM);
}

}  // namespace cdcr::supervisor::detail
