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

namespace cdcr::estimation {

using StateVec = Eigen::Matrix<double, 9, 1>;
using StateCov = Eigen::Matrix<double, 9, 9>;

struct EkfParams {
  double accel_noise_density_mps2_rthz = 6e-4;    ///< white accelerometer noise (MTi-630: 60 ug/sqrt(Hz))
  double accel_bias_random_walk_mps3_rthz = 1e-4; ///< bias random walk
  /// Orientation error of each sample's q_WB (white, per axis). It rotates the specific force, so it
  /// enters as extra acceleration (hence velocity) noise sigma^2 [f_W]x [f_W]x^T: about sigma * 9.81 m/s^2
  /// across gravity, none along it.
  double orientation_noise_rad = 0.005;
  /// Per-cable measurement noise. Must cover the nominal model's error against the real robot
  /// (millimetres, up to a centimetre at large bends), not only the encoders.
  double cable_length_noise_m = 0.002;
  double spool_radius_m = kSpoolRadius_m;                 ///< cable length = rest length - spool radius * angle
  double gate_chi2 = 30.0;                       ///< reject a correction whose NIS exceeds this (4 dof)
  /// After this many consecutive gated corrections the next one is applied anyway (and counted in
  /// forced_count()): without corrections the estimate drifts away and the NIS only grows, so a gate
  /// alone would lock the filter out for good. 0 disables the override.
  int max_consecutive_gated = 10;
  double initial_position_sigma_m = 0.02;
  double initial_velocity_sigma_mps = 0.05;
  double initial_bias_sigma_mps2 = 0.05;
  /// Throws std::invalid_argument naming the value and its limit.
  void validate() const;
  /// Its keys (config/archive.hpp): config::read_params<EkfParams>(section) reads them, print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("accel_noise_density_mps2_rthz", accel_noise_density_mps2_rthz,
            "white accelerometer noise, m/s^2/sqrt(Hz) (MTi-630 datasheet: 60 ug/sqrt(Hz)) (ours)");
    a.visit("accel_bias_random_walk_mps3_rthz", accel_bias_random_walk_mps3_rthz,
            "accelerometer bias random walk, m/s^3/sqrt(Hz): how fast the bias may move (ours)");
    a.visit("orientation_noise_rad", orientation_noise_rad,
            "per-sample orientation error of the IMU's quaternion, rad per axis; a tilt error moves gravity "
            "sideways in a_W, so it enters as extra velocity noise of about this times 9.81 m/s^2 (ours)");
    a.visit("cable_length_noise_m", cable_length_noise_m,
            "cable-length measurement noise, m, per cable: covers encoder quantization AND the nominal model's "
            "error against the real robot (millimetres, up to a centimetre at large bends): raise it if the "
            "normalized innovation (NIS) is persistently above 4 on the rig (ours)");
    a.visit("spool_radius_m", spool_radius_m,
            "motor spool radius, m: cable length = rest length - radius * angle (ours)");
    a.visit("gate_chi2", gate_chi2, "reject a correction whose NIS (4 dof) exceeds this (p ~ 5e-6 at 30) (ours)");
    a.visit("initial_position_sigma_m", initial_position_sigma_m,
            "one-sigma position uncertainty after reset(), m (ours)");
    a.visit("initial_velocity_sigma_mps", initial_velocity_sigma_mps,
            "one-sigma velocity uncertainty after reset(), m/s (ours)");
    a.visit("initial_bias_sigma_mps2", initial_bias_sigma_mps2,
            "one-sigma accelerometer bias uncertainty after reset(), m/s^2 (ours)");
    a.visit("max_consecutive_gated", max_consecutive_gated,
            "after this many gated corrections in a row (0.1 s at 100 Hz) the next one is applied anyway: a "
            "filter that rejects everything drifts and never recovers; 0: never override the gate (ours)");
  }
};

enum class CorrectionStatus : std::uint8_t { kApplied, kGated, kUnreachable, kInvalidInput };

/// Whether a correction is checked against gate_chi2 (kOff: applied whatever its NIS, e.g. while a
/// filter started from a poor prior settles; the NIS is still computed and kept in last_nis()).
enum class Gate : std::uint8_t { kOn, kOff };

class TipEkf {
 public:
  /// Not real-time safe (validates, throws std::invalid_argument). Starts as reset() at the straight
  /// rest pose (0, 0, rest_length_m), at rest. Keeps a reference to model: it must outlive the filter.
  TipEkf(const EkfParams& params, const model::NominalModel& model);

  /// Real-time safe. Zero bias, covariance from the initial_*_sigma parameters; counters are kept.
  void reset(const Vec3& p_WT_m, const Vec3& v_WT_mps) noexcept;
  /// Real-time safe: as reset(p, v) with the given position and velocity sigmas (per axis) instead of
  /// the initial_*_sigma parameters (the bias sigma stays initial_bias_sigma_mps2).
  void reset(const Vec3& p_WT_m, const Vec3& v_WT_mps, double position_sigma_m, double velocity_sigma_mps) noexcept;
  /// Real-time safe: propagates with one IMU sample held over dt_s. Samples with a non-finite value, a
  /// quaternion whose norm is more than 1e-2 off 1, or dt_s <= 0 are skipped and counted.
  void predict(const ImuSample& imu, double dt_s) noexcept;
  /// Real-time safe: cable lengths from encoder angles (angle_rad of MotorReading).
  CorrectionStatus correct_encoders(const Vec4& motor_angle_rad) noexcept;
  /// Real-time safe: correction with cable lengths directly. kUnreachable (nothing changes) when no
  /// constant-curvature arc reaches the estimated tip; kGated when the NIS exceeds gate_chi2.
  CorrectionStatus correct_cable_lengths(const Vec4& lengths_m) noexcept { return correct_cable_lengths(lengths_m, Gate::kOn); }
  /// As above; Gate::kOff applies the correction whatever its NIS (never kGated, nothing counted as
  /// gated or forced, and the consecutive-gated run is ended).
  CorrectionStatus correct_cable_lengths(const Vec4& lengths_m, Gate gate) noexcept;

  Vec3 position_m() const noexcept { return x_.segment<3>(0); }
  Vec3 velocity_mps() const noexcept { return x_.segment<3>(3); }
  Vec3 accel_bias_mps2() const noexcept { return x_.segment<3>(6); }
  const StateVec& state() const noexcept { return x_; }
  const StateCov& covariance() const noexcept { return P_; }
  double last_nis() const noexcept { return last_nis_; }
  std::uint64_t gated_count() const noexcept { return gated_; }
  /// Non-finite IMU samples, non-positive or non-finite dt, non-finite cable lengths or encoder angles.
  std::uint64_t skipped_count() const noexcept { return skipped_; }
  /// Corrections applied despite their NIS, after max_consecutive_gated gated ones in a row.
  std::uint64_t forced_count() const noexcept { return forced_; }

 private:
  EkfParams params_;
  const model::NominalModel& model_;
  StateVec x_ = StateVec::Zero();
  StateCov P_ = StateCov::Identity();
  double last_nis_ = 0.0;
  std::uint64_t gated_ = 0;
  std::uint64_t skipped_ = 0;
  std::uint64_t forced_ = 0;
  int consecutive_gated_ = 0;
};

}  // namespace cdcr::estimation
