#include "estimator/collocated_feedback.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

namespace cdcr::estimation {

void CollocatedParams::validate() const {
  // Below 20 ms the correction reaches the modes it exists to keep out; above 100 s it follows nothing.
  if (!(correction_time_constant_s >= 0.02 && correction_time_constant_s <= 100.0))
    throw std::invalid_argument(fmt::format(
        "feedback.correction_time_constant_s = {} must be in [0.02, 100] s", correction_time_constant_s));
  if (correction_order != 1 && correction_order != 2)
    throw std::invalid_argument(fmt::format("feedback.correction_order = {} must be 1 or 2", correction_order));
  if (!(max_mismatch_m > 0.0 && max_mismatch_m <= 0.3))
    throw std::invalid_argument(fmt::format("feedback.max_mismatch_m = {} must be in (0, 0.3] m", max_mismatch_m));
  if (!(orientation_weight >= 0.0 && orientation_weight <= 1.0))
    throw std::invalid_argument(fmt::format("feedback.orientation_weight = {} must be in [0, 1]", orientation_weight));
}

CollocatedFeedback::CollocatedFeedback(const CollocatedParams& params, const model::NominalModel& model)
    : params_(params), model_(&model) {
  params_.validate();
}

void CollocatedFeedback::reset() noexcept {
  correction_m_.setZero();
  correction_rate_mps_.setZero();
  has_correction_ = false;
}

Vec4 CollocatedFeedback::cable_lengths_m(const Vec4& motor_angle_rad) const noexcept {
  const model::NominalParams& mp = model_->params();
  return Vec4::Constant(mp.rest_length_m) - mp.spool_radius_m * motor_angle_rad;
}

Vec4 CollocatedFeedback::cable_rates_mps(const Vec4& motor_speed_radps) const noexcept {
  return -model_->params().spool_radius_m * motor_speed_radps;
}

bool CollocatedFeedback::kinematic_tip(const Vec4& cable_length_m, const Vec4& cable_rate_mps, Vec3& p_WT_m,
                                       Vec3& v_WT_mps) const noexcept {
  if (!cable_length_m.allFinite() || !cable_rate_mps.allFinite() || !(cable_length_m.minCoeff() > 0.0)) return false;
  // The cable map is linear (l = A q), so its least-squares inverse maps rates too.
  const Vec3 q = model_->configuration_from_cable_lengths(cable_length_m);
  const Vec3 q_dot = model_->configuration_from_cable_lengths(cable_rate_mps);
  if (!(q.z() > 0.0)) return false;
  p_WT_m = model_->tip_position(q);
  v_WT_mps = model_->tip_jacobian(q) * q_dot;
  return p_WT_m.allFinite() && v_WT_mps.allFinite();
}

FeedbackStatus CollocatedFeedback::update(const Vec4& cable_length_m, const Vec4& cable_rate_mps,
                                          const Vec3* p_abs_WT_m, double dt_s) noexcept {
  Vec3 p, v;
  if (!(dt_s > 0.0) || !std::isfinite(dt_s) || !kinematic_tip(cable_length_m, cable_rate_mps, p, v)) {
    ++invalid_;
    return FeedbackStatus::kInvalidInput;
  }
  p_kin_m_ = p;
  v_kin_mps_ = v;
  has_fast_ = true;
  if (p_abs_WT_m == nullptr) return FeedbackStatus::kOk;
  const Vec3 mismatch = *p_abs_WT_m - p_kin_m_;
  if (!mismatch.allFinite() || mismatch.norm() > params_.max_mismatch_m) {
    ++refused_;
    return FeedbackStatus::kMismatchRefused;
  }
  if (!has_correction_) {
    // The first measurement sets the correction outright: no filter transient at the start.
    correction_m_ = mismatch;
    correction_rate_mps_.setZero();
    has_correction_ = true;
    return FeedbackStatus::kOk;
  }
  const double omega = 1.0 / params_.correction_time_constant_s;
  const Vec3 e = mismatch - correction_m_;
  if (params_.correction_order == 1) {
    // Exact discretisation of c_dot = (m - c) / tau for m held over dt.
    correction_m_ += (1.0 - std::exp(-dt_s * omega)) * e;
  } else {
    // c_dot = r + 2 omega (m - c), r_dot = omega^2 (m - c): poles at -omega (double), semi-implicit.
    // Stable for omega h well below 1: a longer gap between samples (or a forged time stamp) is
    // integrated as 0.1 tau, so the correction moves as over that step, never by the whole gap.
    const double h = std::min(dt_s, 0.1 * params_.correction_time_constant_s);
    correction_rate_mps_ += h * omega * omega * e;
    correction_m_ += h * (correction_rate_mps_ + 2.0 * omega * e);
  }
  return FeedbackStatus::kOk;
}

bool tip_from_orientation(const model::NominalModel& model, const Quat& q_WB, double arc_length_m,
                          Vec3& p_WT_m) noexcept {
  if (!q_WB.coeffs().allFinite() || std::abs(q_WB.norm() - 1.0) > 1e-2 || !(arc_length_m > 0.0) ||
      !std::isfinite(arc_length_m))
    return false;
  const Vec3 tangent = q_WB.normalized() * Vec3::UnitZ();
  const double lateral = std::hypot(tangent.x(), tangent.y());
  const double theta = std::atan2(lateral, tangent.z());
  if (theta >= std::numbers::pi - 1e-6) return false;
  Vec3 q(0.0, 0.0, arc_length_m);
  if (lateral > 1e-12) {
    q.x() = theta * tangent.x() / lateral;
    q.y() = theta * tangent.y() / lateral;
  }
  p_WT_m = model.tip_position(q);
  return p_WT_m.allFinite();
}

bool tip_from_orientation(const model::NominalModel& model, const Quat& q_WB, const Vec4& cable_length_m,
                          Vec3& p_WT_m) noexcept {
  return cable_length_m.allFinite() &&
         tip_from_orientation(model, q_WB, model.configuration_from_cable_lengths(cable_length_m).z(), p_WT_m);
}

bool absolute_tip(const CollocatedParams& params, const model::NominalModel& model, const Vec3& p_ekf_m,
                  bool ekf_valid, const Quat* q_WB, const Vec4& cable_length_m, Vec3& p_WT_m) noexcept {
  using Source = CollocatedParams::AbsoluteSource;
  Vec3 p_orientation;
  const bool have_orientation = params.absolute_source != Source::kEkf && q_WB != nullptr &&
                                tip_from_orientation(model, *q_WB, cable_length_m, p_orientation);
  switch (params.absolute_source) {
    case Source::kEkf:
      p_WT_m = p_ekf_m;
      return ekf_valid;
    case Source::kOrientation:
      p_WT_m = p_orientation;
      return have_orientation;
    case Source::kFused:
      if (!ekf_valid) {
        p_WT_m = p_orientation;
        return have_orientation;
      }
      p_WT_m = have_orientation ? ((1.0 - params.orientation_weight) * p_ekf_m + params.orientation_weight * p_orientation)
                                : p_ekf_m;
      return true;
  }
  return false;
}

}  // namespace cdcr::estimation
