#pragma once
/// @file
/// EKF for the tip's position and velocity from tip IMU samples, corrected by the cable lengths the
/// motor encoders give, mapped through the nominal constant-curvature kinematics, so that the double
/// integration of the accelerometer does not drift.
///
/// State x = [p_WT (3), v_WT (3), b_a accelerometer bias in B (3)]. Prediction: a_W = R_WB (f_B - b_a)
/// + g_W. Correction: z = four cable lengths, h(x) = cable_lengths(configuration_from_tip(p)).

#include <Eigen/Core>

#include "model/nominal_model.hpp"
#include "model/types.hpp"

namespace YAML { class Node; }

namespace cdcr::estimation {

using StateVec = Eigen::Matrix<double, 9, 1>;
using StateCov = Eigen::Matrix<double, 9, 9>;

struct EkfParams {
  double accel_noise_density_mps2_rthz = 6e-4;    ///< white accelerometer noise (MTi-630: 60 ug/sqrt(Hz))
  double accel_bias_random_walk_mps3_rthz = 1e-4; ///< bias random walk
  double orientation_noise_rad = 0.005;          ///< orientation error, enters a_W through g
  double cable_length_noise_m = 0.002;           ///< measurement noise incl. nominal-model error
  double spool_radius_m = 0.015;                 ///< cable length = rest length - spool radius * angle
  double gate_chi2 = 30.0;                       ///< reject a correction whose NIS exceeds this (4 dof)
  double initial_position_sigma_m = 0.02;
  double initial_velocity_sigma_mps = 0.05;
  double initial_bias_sigma_mps2 = 0.05;
  /// Throws std::invalid_argument naming the value and its limit.
  void validate() const;
  static EkfParams from_yaml(const YAML::Node& node);  ///< missing keys keep defaults
};

enum class CorrectionStatus : std::uint8_t { kApplied, kGated, kUnreachable, kInvalidInput };

class TipEkf {
 public:
  /// Not real-time safe (validates, throws std::invalid_argument).
  TipEkf(const EkfParams& params, const model::NominalModel& model);

  /// Real-time safe.
  void reset(const Vec3& p_WT_m, const Vec3& v_WT_mps) noexcept;
  /// Real-time safe: propagates with one IMU sample over dt_s. Non-finite samples are skipped and counted.
  void predict(const ImuSample& imu, double dt_s) noexcept;
  /// Real-time safe: cable lengths from encoder angles (angle_rad of MotorReading).
  CorrectionStatus correct_encoders(const Vec4& motor_angle_rad) noexcept;
  /// Real-time safe: correction with cable lengths directly.
  CorrectionStatus correct_cable_lengths(const Vec4& lengths_m) noexcept;

  Vec3 position_m() const noexcept { return x_.segment<3>(0); }
  Vec3 velocity_mps() const noexcept { return x_.segment<3>(3); }
  Vec3 accel_bias_mps2() const noexcept { return x_.segment<3>(6); }
  const StateVec& state() const noexcept { return x_; }
  const StateCov& covariance() const noexcept { return P_; }
  double last_nis() const noexcept { return last_nis_; }
  std::uint64_t gated_count() const noexcept { return gated_; }
  std::uint64_t skipped_count() const noexcept { return skipped_; }

 private:
  EkfParams params_;
  const model::NominalModel& model_;
  StateVec x_ = StateVec::Zero();
  StateCov P_ = StateCov::Identity();
  double last_nis_ = 0.0;
  std::uint64_t gated_ = 0;
  std::uint64_t skipped_ = 0;
};

}  // namespace cdcr::estimation
