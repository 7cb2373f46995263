#pragma once
// Helpers shared by the plant tests.
#include <cmath>

#include "plant/plant.hpp"
#include "plant/plant_params.hpp"

namespace cdcr::plant::test {

/// Air, no gravity, no springs, cables slack: the bare rod.
inline PlantParams bare_rod(int disks) {
  PlantParams p;
  p.disks.count = disks;
  p.gravity_mps2 = 0.0;
  p.springs.enabled = false;
  p.cables.rest_length_offset_m = 0.05;
  return p;
}

/// Runs with a constant tip load plus a test-side viscous damper on the tip (c_Ns_per_m), which
/// damps the slow first bending mode and vanishes in the static equilibrium.
inline void settle(Plant& plant, const Vec3& tip_force_N, double c_Ns_per_m, double duration_s) {
  const int steps = static_cast<int>(std::lround(duration_s / 1.0e-3));
  for (int i = 0; i < steps; ++i) {
    plant.set_external_tip_force_W(tip_force_N - c_Ns_per_m * plant.tip_truth().v_WT_mps);
    plant.step(1.0e-3);
  }
  plant.set_external_tip_force_W(tip_force_N);
}

/// Rotation angle of q about +y (small-angle exact enough for the tip tilt in the x-z plane).
inline double tilt_about_y(const Quat& q) {
  const Vec3 z = q * Vec3::UnitZ();
  return std::atan2(z.x(), z.z());
}

}  // namespace cdcr::plant::test
