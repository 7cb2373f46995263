#pragma once
/// @file
/// Task-space force T0 -> four cable tensions through the nominal model, shared by every algorithm.

#include <cstdint>

#include "controller/controller_params.hpp"
#include "model/nominal_model.hpp"

namespace cdcr::control {

/// What one allocation did besides solving.
struct AllocationResult {
  Vec4 tension_N = Vec4::Zero();
  bool raised_to_floor = false;   ///< all tensions raised along the axial direction: axial force changed
  bool clamped_at_max = false;    ///< at least one tension cut to the ceiling: bending moment changed
  bool saturated() const noexcept { return raised_to_floor || clamped_at_max; }
};

/// tau_q = J^T T0, then tensions T with -C^T T = tau_q (C = dl/dq): the minimum-norm solution plus the
/// null-space component that maximises the smallest tension; if that is still below the pretension
/// floor, every tension is raised along the direction that changes only the axial force; finally
/// tensions above the ceiling are clamped. Counts every cycle that needed a floor raise or a clamp.
class TensionAllocator {
 public:
  TensionAllocator() = default;
  /// Not real-time safe. Throws std::invalid_argument if the cable layout cannot pretension the
  /// robot without bending it (the axial direction must have all-positive entries).
  void configure(const model::NominalModel& model, const AllocationParams& params);

  /// Real-time safe. tip_jacobian = d p_WT / dq at the current configuration.
  AllocationResult allocate(const Mat3& tip_jacobian, const Vec3& task_force_N) noexcept;

  const AllocationParams& params() const noexcept { return params_; }
  std::uint64_t floor_count() const noexcept { return floor_count_; }
  std::uint64_t ceiling_count() const noexcept { return ceiling_count_; }
  /// The unit null-space direction of -C^T ((1, -1, 1, -1) / 2 for the usual layout).
  const Vec4& null_direction() const noexcept { return null_; }

 private:
  AllocationParams params_;
  Eigen::Matrix<double, kNumCables, 3> pinv_ = Eigen::Matrix<double, kNumCables, 3>::Zero();  ///< (-C^T)^+
  Vec4 null_ = Vec4::Zero();
  Vec4 axial_ = Vec4::Constant(1.0);  ///< changes only the axial generalized force, max entry 1
  std::uint64_t floor_count_ = 0;
  std::uint64_t ceiling_count_ = 0;
};

}  // namespace cdcr::control
