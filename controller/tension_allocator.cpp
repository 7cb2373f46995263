#include "controller/tension_allocator.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>

namespace cdcr::control {

void TensionAllocator::configure(const model::NominalModel& model, const AllocationParams& params) {
  params.validate();
  params_ = params;
  const Mat34 a = -model.cable_jacobian().transpose();  // tau_q = a T
  pinv_ = a.transpose() * (a * a.transpose()).inverse();
  // Null vector of the 3x4 map by the generalized cross product: n_i = (-1)^i det(a without column i),
  // exact and orthogonal to every row of a.
  for (int i = 0; i < kNumCables; ++i) {
    Mat3 minor;
    for (int j = 0, col = 0; j < kNumCables; ++j)
      if (j != i) minor.col(col++) = a.col(j);
    null_(i) = (i % 2 == 0 ? 1.0 : -1.0) * minor.determinant();
  }
  null_.normalize();
  if (null_(0) < 0.0) null_ = -null_;
  // Pure axial compression: the minimum-norm tensions that produce tau = (0, 0, -1).
  axial_ = pinv_ * Vec3(0.0, 0.0, -1.0);
  if (axial_.minCoeff() <= 1e-9 * axial_.cwiseAbs().maxCoeff())
    throw std::invalid_argument(
        "controllers.allocation: the cable layout cannot raise every tension without bending (axial "
        "direction has a non-positive entry)");
  axial_ /= axial_.maxCoeff();
  floor_count_ = ceiling_count_ = 0;
}

AllocationResult TensionAllocator::allocate(const Mat3& tip_jacobian, const Vec3& task_force_N) noexcept {
  AllocationResult out;
  const Vec3 tau_q = tip_jacobian.transpose() * task_force_N;  // virtual work: tau = J^T F
  const Vec4 base = pinv_ * tau_q;

  // Maximise min_i (base_i + alpha null_i): a concave piecewise-linear function of alpha whose maximum
  // sits where a rising and a falling line cross.
  double best_alpha = 0.0, best_min = base.minCoeff();
  for (int i = 0; i < kNumCables; ++i) {
    if (null_(i) <= 1e-12) continue;
    for (int j = 0; j < kNumCables; ++j) {
      if (null_(j) >= -1e-12) continue;
      const double alpha = (base(j) - base(i)) / (null_(i) - null_(j));
      const double value = (base + alpha * null_).minCoeff();
      if (value > best_min) {
        best_min = value;
        best_alpha = alpha;
      }
    }
  }
  Vec4 t = base + best_alpha * null_;

  const double floor = params_.pretension_N;
  double raise = 0.0;
  for (int i = 0; i < kNumCables; ++i) raise = std::max(raise, (floor - t(i)) / axial_(i));
  if (raise > 0.0) {
    t += raise * axial_;
    out.raised_to_floor = true;
    ++floor_count_;
  }
  if (t.maxCoeff() > params_.max_tension_N) {
    out.clamped_at_max = true;
    ++ceiling_count_;
  }
  // The final clamp on both sides also catches round-off right at the floor.
  out.tension_N = t.cwiseMax(floor).cwiseMin(params_.max_tension_N);
  return out;
}

}  // namespace cdcr::control
