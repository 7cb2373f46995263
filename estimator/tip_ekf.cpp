#include "estimator/tip_ekf.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace cdcr::estimation {
namespace {

const Vec3 kGravity_W_mps2(0.0, 0.0, -9.81);

/// A quaternion whose norm is this far from 1 is not an orientation (a corrupted sample), not merely
/// float32 rounding (1e-7): skip it rather than normalize garbage into a plausible rotation.
constexpr double kQuaternionNormTolerance = 1e-2;

void require_positive(const char* key, double value) {
  if (!std::isfinite(value) || value <= 0.0) {
    std::ostringstream msg;
    msg << "estimator." << key << " = " << value << " must be finite and above the minimum 0";
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace

void EkfParams::validate() const {
  require_positive("accel_noise_density_mps2_rthz", accel_noise_density_mps2_rthz);
  require_positive("accel_bias_random_walk_mps3_rthz", accel_bias_random_walk_mps3_rthz);
  require_positive("orientation_noise_rad", orientation_noise_rad);
  require_positive("cable_length_noise_m", cable_length_noise_m);
  require_positive("spool_radius_m", spool_radius_m);
  require_positive("gate_chi2", gate_chi2);
  if (max_consecutive_gated < 0) {
    throw std::invalid_argument("estimator.max_consecutive_gated = " + std::to_string(max_consecutive_gated) +
                                " is below the minimum 0");
  }
  require_positive("initial_position_sigma_m", initial_position_sigma_m);
  require_positive("initial_velocity_sigma_mps", initial_velocity_sigma_mps);
  require_positive("initial_bias_sigma_mps2", initial_bias_sigma_mps2);
}

TipEkf::TipEkf(const EkfParams& params, const model::NominalModel& model) : params_(params), model_(model) {
  params_.validate();
  reset(Vec3(0.0, 0.0, model_.params().rest_length_m), Vec3::Zero());
}

void TipEkf::reset(const Vec3& p_WT_m, const Vec3& v_WT_mps) noexcept {
  reset(p_WT_m, v_WT_mps, params_.initial_position_sigma_m, params_.initial_velocity_sigma_mps);
}

void TipEkf::reset(const Vec3& p_WT_m, const Vec3& v_WT_mps, double position_sigma_m,
                   double velocity_sigma_mps) noexcept {
  x_.segment<3>(0) = p_WT_m;
  x_.segment<3>(3) = v_WT_mps;
  x_.segment<3>(6).setZero();
  const double sp = position_sigma_m;
  const double sv = velocity_sigma_mps;
  const double sb = params_.initial_bias_sigma_mps2;
  StateVec var;
  var << sp * sp, sp * sp, sp * sp, sv * sv, sv * sv, sv * sv, sb * sb, sb * sb, sb * sb;
  P_ = var.asDiagonal();
  last_nis_ = 0.0;
  consecutive_gated_ = 0;
}

void TipEkf::predict(const ImuSample& imu, double dt_s) noexcept {
  const Eigen::Vector4d q_coeffs = imu.q_WB.coeffs();
  if (!std::isfinite(dt_s) || dt_s <= 0.0 || !imu.specific_force_B_mps2.allFinite() || !q_coeffs.allFinite() ||
      std::abs(q_coeffs.norm() - 1.0) > kQuaternionNormTolerance) {
    ++skipped_;
    return;
  }
  const Mat3 R_WB = imu.q_WB.normalized().toRotationMatrix();
  const Vec3 f_W = R_WB * (imu.specific_force_B_mps2 - x_.segment<3>(6));  // bias-free specific force in W
  const Vec3 a_W = f_W + kGravity_W_mps2;
  const double dt2 = dt_s * dt_s;

  // The sample is held constant over dt (zero-order hold), which is exact for the mean to O(dt^3).
  x_.segment<3>(0) += x_.segment<3>(3) * dt_s + 0.5 * dt2 * a_W;
  x_.segment<3>(3) += dt_s * a_W;

  StateCov F = StateCov::Identity();
  F.block<3, 3>(0, 3) = dt_s * Mat3::Identity();
  F.block<3, 3>(0, 6) = -0.5 * dt2 * R_WB;
  F.block<3, 3>(3, 6) = -dt_s * R_WB;

  // Acceleration noise per sample, held over dt like the sample itself (so p and v see it through
  // G = [dt^2/2; dt]):
  //  - accelerometer white noise: per-sample variance density^2 / dt, isotropic (rotation-invariant);
  //  - orientation error dtheta (per sample, variance orientation_noise^2 per axis): a_W changes by
  //    -[f_W]x dtheta, covariance sigma^2 [f_W]x [f_W]x^T = sigma^2 (|f_W|^2 I - f_W f_W^T). At rest this is
  //    sigma * g across gravity and nothing along it: a tilt error moves gravity sideways.
  const double s_a = params_.accel_noise_density_mps2_rthz;
  const double s_th = params_.orientation_noise_rad;
  const Mat3 accel_cov = (s_a * s_a / dt_s) * Mat3::Identity() +
                         (s_th * s_th) * (f_W.squaredNorm() * Mat3::Identity() - f_W * f_W.transpose());
  const double s_b = params_.accel_bias_random_walk_mps3_rthz;

  StateCov FP;
  FP.noalias() = F * P_;
  P_.noalias() = FP * F.transpose();
  P_.block<3, 3>(0, 0) += (0.25 * dt2 * dt2) * accel_cov;
  P_.block<3, 3>(0, 3) += (0.5 * dt2 * dt_s) * accel_cov;
  P_.block<3, 3>(3, 0) += (0.5 * dt2 * dt_s) * accel_cov;
  P_.block<3, 3>(3, 3) += dt2 * accel_cov;
  P_.block<3, 3>(6, 6).diagonal().array() += s_b * s_b * dt_s;
  P_ = 0.5 * (P_ + P_.transpose()).eval();
}

CorrectionStatus TipEkf::correct_encoders(const Vec4& motor_angle_rad) noexcept {
  const Vec4 lengths_m = Vec4::Constant(model_.params().rest_length_m) - params_.spool_radius_m * motor_angle_rad;
  return correct_cable_lengths(lengths_m);
}

CorrectionStatus TipEkf::correct_cable_lengths(const Vec4& lengths_m, Gate gate) noexcept {
  if (!lengths_m.allFinite()) {
    ++skipped_;
    return CorrectionStatus::kInvalidInput;
  }
  Vec3 q;
  if (!model_.configuration_from_tip(x_.segment<3>(0), q)) return CorrectionStatus::kUnreachable;
  Mat3 dq_dp;
  bool invertible = false;
  double det = 0.0;
  model_.tip_jacobian(q).computeInverseAndDetWithCheck(dq_dp, det, invertible, 1e-12);
  if (!invertible) return CorrectionStatus::kUnreachable;

  // H = [dl/dq dq/dp, 0, 0]: only the position block is non-zero, so work with it alone.
  const Mat43 H_p = model_.cable_jacobian() * dq_dp;
  const Vec4 innovation_m = lengths_m - model_.cable_lengths(q);
  const double r = params_.cable_length_noise_m * params_.cable_length_noise_m;
  const Eigen::Matrix<double, 9, 4> PHt = P_.leftCols<3>() * H_p.transpose();
  Eigen::Matrix4d S = H_p * PHt.topRows<3>();
  S.diagonal().array() += r;
  const Eigen::LLT<Eigen::Matrix4d> llt(S);
  if (llt.info() != Eigen::Success) {
    ++skipped_;
    return CorrectionStatus::kInvalidInput;
  }
  const double nis = innovation_m.dot(llt.solve(innovation_m));
  if (!std::isfinite(nis)) {
    ++skipped_;
    return CorrectionStatus::kInvalidInput;
  }
  last_nis_ = nis;
  if (gate == Gate::kOn && nis > params_.gate_chi2) {
    if (params_.max_consecutive_gated == 0 || consecutive_gated_ < params_.max_consecutive_gated) {
      ++gated_;
      ++consecutive_gated_;
      return CorrectionStatus::kGated;
    }
    ++forced_;
  }
  consecutive_gated_ = 0;
  const Eigen::Matrix<double, 9, 4> K = llt.solve(PHt.transpose()).transpose();
  x_.noalias() += K * innovation_m;

  // Joseph form, (I - K H) P (I - K H)^T + K R K^T: stays symmetric positive semi-definite even with a
  // gain that is not exactly optimal (rounding, the linearisation point moving).
  StateCov A = StateCov::Identity();
  A.leftCols<3>().noalias() -= K * H_p;
  StateCov AP;
  AP.noalias() = A * P_;
  P_.noalias() = AP * A.transpose();
  P_.noalias() += r * K * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose()).eval();
  return CorrectionStatus::kApplied;
}

}  // namespace cdcr::estimation
