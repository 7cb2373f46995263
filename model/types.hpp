#pragma once
/// @file
/// Shared fixed-size types and the sensor samples that cross component boundaries.
/// Frames: W is the world frame at the backbone's base (z up, along the straight backbone);
/// B is the body frame of the last disk (the tip), where the IMU sits. SI units throughout.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstddef>
#include <cstdint>

#include "model/rig_constants.hpp"

namespace cdcr {

inline constexpr int kNumCables = 4;

using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Matrix<double, kNumCables, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat43 = Eigen::Matrix<double, kNumCables, 3>;
using Mat34 = Eigen::Matrix<double, 3, kNumCables>;
using Quat = Eigen::Quaterniond;

inline constexpr double kCmPerM = 100.0;

/// The IDL's fixed arrays (double[3], double[4]) to and from fixed-size Eigen vectors, where a
/// sample crosses the wire. Real-time safe.
inline Vec3 vec3(const std::array<double, 3>& a) noexcept { return Vec3(a[0], a[1], a[2]); }
inline Vec4 vec4(const std::array<double, 4>& a) noexcept { return Vec4(a[0], a[1], a[2], a[3]); }
template <int N, std::size_t M>
  requires(N >= 0 && static_cast<std::size_t>(N) <= M)
void put(std::array<double, M>& a, const Eigen::Matrix<double, N, 1>& v) noexcept {
  for (int i = 0; i < N; ++i) a[static_cast<std::size_t>(i)] = v(i);
}
template <int N>
std::array<double, static_cast<std::size_t>(N)> to_array(const Eigen::Matrix<double, N, 1>& v) noexcept {
  std::array<double, static_cast<std::size_t>(N)> a{};
  put(a, v);
  return a;
}

/// One sample of a tip IMU like the Xsens MTi-630 (what its MTData2 packets carry).
struct ImuSample {
  double t_s = 0.0;                   ///< sample time on the plant's (or rig's) clock
  std::uint32_t counter = 0;          ///< packet counter, increments by one per sample
  Vec3 specific_force_B_mps2 = Vec3::Zero();  ///< accelerometer: R_WB^T (a_WB - g_W), with bias and noise
  Vec3 rate_of_turn_B_radps = Vec3::Zero();   ///< gyroscope, with bias and noise
  Quat q_WB = Quat::Identity();       ///< the device's orientation estimate (small noise)
};

/// One reading of the four motors' encoders and current sensors (output-shaft side).
struct MotorReading {
  double t_s = 0.0;
  Vec4 angle_rad = Vec4::Zero();      ///< output shaft angle; zero = cable length at the rest pose; + winds cable in
  Vec4 speed_radps = Vec4::Zero();
  Vec4 torque_Nm = Vec4::Zero();      ///< output torque the drive reports (from its current)
};

/// The true state of the tip (simulation only: used to score tracking and as `truth` feedback).
struct TipState {
  double t_s = 0.0;
  Vec3 p_WT_m = Vec3::Zero();
  Vec3 v_WT_mps = Vec3::Zero();
  Vec3 a_WT_mps2 = Vec3::Zero();
  Quat q_WT = Quat::Identity();
};

/// A point on the desired tip trajectory, with analytic derivatives.
struct ReferenceSample {
  Vec3 p_m = Vec3::Zero();
  Vec3 v_mps = Vec3::Zero();
  Vec3 a_mps2 = Vec3::Zero();
};

}  // namespace cdcr
