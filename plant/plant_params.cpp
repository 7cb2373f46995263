#include "plant/plant_params.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace cdcr::plant {
namespace {

std::string fmt_value(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

void require_finite(const std::string& key, double v) {
  if (!std::isfinite(v)) throw std::invalid_argument(key + " = " + fmt_value(v) + " is not finite");
}
void require_positive(const std::string& key, double v) {
  require_finite(key, v);
  if (!(v > 0.0)) throw std::invalid_argument(key + " = " + fmt_value(v) + " must be > 0");
}
void require_non_negative(const std::string& key, double v) {
  require_finite(key, v);
  if (v < 0.0) throw std::invalid_argument(key + " = " + fmt_value(v) + " is below the minimum 0");
}
void require_range(const std::string& key, double v, double lo, double hi) {
  require_finite(key, v);
  if (v < lo) throw std::invalid_argument(key + " = " + fmt_value(v) + " is below the minimum " + fmt_value(lo));
  if (v > hi) throw std::invalid_argument(key + " = " + fmt_value(v) + " is above the maximum " + fmt_value(hi));
}

}  // namespace

void PlantParams::validate() const {
  require_range("plant.substep_s", substep_s, 1.0e-6, 1.0e-3);
  require_range("plant.gravity_mps2", gravity_mps2, 0.0, 100.0);

  require_positive("plant.rod.length_m", rod.length_m);
  require_positive("plant.rod.diameter_m", rod.diameter_m);
  require_positive("plant.rod.youngs_modulus_Pa", rod.youngs_modulus_Pa);
  require_positive("plant.rod.shear_modulus_Pa", rod.shear_modulus_Pa);
  require_positive("plant.rod.density_kg_per_m3", rod.density_kg_per_m3);
  require_range("plant.rod.shear_coefficient", rod.shear_coefficient, 0.1, 1.0);
  require_range("plant.rod.damping_ratio", rod.damping_ratio, 0.0, 2.0);

  if (disks.count < 2)
    throw std::invalid_argument("plant.disks.count = " + std::to_string(disks.count) + " is below the minimum 2");
  if (disks.count > 64)
    throw std::invalid_argument("plant.disks.count = " + std::to_string(disks.count) + " is above the maximum 64");
  require_positive("plant.disks.diameter_m", disks.diameter_m);
  require_positive("plant.disks.thickness_m", disks.thickness_m);
  require_positive("plant.disks.density_kg_per_m3", disks.density_kg_per_m3);
  if (disks.thickness_m >= rod.length_m / disks.count)
    throw std::invalid_argument("plant.disks.thickness_m = " + fmt_value(disks.thickness_m) +
                                " is not below the gap length " + fmt_value(rod.length_m / disks.count));

  if (springs.per_gap < 0 || springs.per_gap > 16)
    throw std::invalid_argument("plant.springs.per_gap = " + std::to_string(springs.per_gap) +
                                " is outside [0, 16]");
  require_range("plant.springs.radius_m", springs.radius_m, 0.0, disks.diameter_m / 2);
  require_finite("plant.springs.first_angle_rad", springs.first_angle_rad);
  require_non_negative("plant.springs.stiffness_N_per_m", springs.stiffness_N_per_m);
  require_non_negative("plant.springs.damping_Ns_per_m", springs.damping_Ns_per_m);
  require_range("plant.springs.solid_length_fraction", springs.solid_length_fraction, 0.0, 1.0);
  require_non_negative("plant.springs.contact_stiffness_N_per_m", springs.contact_stiffness_N_per_m);
  require_range("plant.springs.wire_diameter_m", springs.wire_diameter_m, 1.0e-5, 0.01);
  require_range("plant.springs.mean_coil_diameter_m", springs.mean_coil_diameter_m, 2.0 * springs.wire_diameter_m,
                disks.diameter_m / 2);
  require_range("plant.springs.active_coils", springs.active_coils, 1.0, 1000.0);
  require_positive("plant.springs.wire_youngs_modulus_Pa", springs.wire_youngs_modulus_Pa);
  require_positive("plant.springs.wire_shear_modulus_Pa", springs.wire_shear_modulus_Pa);
  if (springs.enabled && springs.clamped) {
    // The clamped spring's lateral rate comes from the helix; its axial rate must be the one modelled.
    const double k_helix = springs.wire_shear_modulus_Pa * std::pow(springs.wire_diameter_m, 4) /
                           (8.0 * std::pow(springs.mean_coil_diameter_m, 3) * springs.active_coils);
    if (!(std::abs(k_helix - springs.stiffness_N_per_m) <= 0.01 * springs.stiffness_N_per_m))
      throw std::invalid_argument("plant.springs: the helix (wire_diameter_m, mean_coil_diameter_m, active_coils, "
                                  "wire_shear_modulus_Pa) has the axial rate G d^4 / (8 D^3 n) = " +
                                  fmt_value(k_helix) + " N/m, not within 1 % of plant.springs.stiffness_N_per_m = " +
                                  fmt_value(springs.stiffness_N_per_m));
  }

  require_range("plant.cables.hole_radius_m", cables.hole_radius_m, 1.0e-4, disks.diameter_m / 2);
  require_positive("plant.cables.axial_stiffness_N", cables.axial_stiffness_N);
  require_non_negative("plant.cables.damping_Ns_per_m", cables.damping_Ns_per_m);
  require_range("plant.cables.rest_length_offset_m", cables.rest_length_offset_m, -0.1 * rod.length_m,
                rod.length_m);
  require_range("plant.cables.friction_coefficient", cables.friction_coefficient, 0.0, 1.0);
  require_range("plant.cables.friction_smoothing_speed_mps", cables.friction_smoothing_speed_mps, 1.0e-4, 1.0);

  require_positive("plant.motors.torque_limit_Nm", motors.torque_limit_Nm);
  require_positive("plant.motors.no_load_speed_radps", motors.no_load_speed_radps);
  require_range("plant.motors.gear_ratio", motors.gear_ratio, 1.0, 1000.0);
  require_positive("plant.motors.spool_radius_m", motors.spool_radius_m);
  require_positive("plant.motors.output_inertia_kg_m2", motors.output_inertia_kg_m2);
  require_positive("plant.motors.torque_time_constant_s", motors.torque_time_constant_s);
  require_non_negative("plant.motors.coulomb_friction_Nm", motors.coulomb_friction_Nm);
  require_positive("plant.motors.friction_smoothing_radps", motors.friction_smoothing_radps);
  require_non_negative("plant.motors.viscous_friction_Nms_per_rad", motors.viscous_friction_Nms_per_rad);
  if (motors.encoder_bits < 8 || motors.encoder_bits > 32)
    throw std::invalid_argument("plant.motors.encoder_bits = " + std::to_string(motors.encoder_bits) +
                                " is outside [8, 32]");
  require_non_negative("plant.motors.torque_noise_Nm", motors.torque_noise_Nm);
  require_non_negative("plant.motors.speed_noise_radps", motors.speed_noise_radps);

  require_positive("plant.water.density_kg_per_m3", water.density_kg_per_m3);
  require_non_negative("plant.water.disk_axial_drag_coefficient", water.disk_axial_drag_coefficient);
  require_non_negative("plant.water.disk_lateral_drag_coefficient", water.disk_lateral_drag_coefficient);
  require_non_negative("plant.water.rod_drag_coefficient", water.rod_drag_coefficient);
  require_non_negative("plant.water.lateral_added_mass_coefficient", water.lateral_added_mass_coefficient);
  require_non_negative("plant.water.axial_added_mass_coefficient", water.axial_added_mass_coefficient);
  require_non_negative("plant.water.rocking_added_inertia_coefficient", water.rocking_added_inertia_coefficient);
  require_non_negative("plant.water.rocking_drag_coefficient", water.rocking_drag_coefficient);
  require_range("plant.water.kinematic_viscosity_m2_per_s", water.kinematic_viscosity_m2_per_s, 1.0e-8, 1.0e-2);
  require_range("plant.water.linear_drag_reference_frequency_radps", water.linear_drag_reference_frequency_radps,
                0.01, 1.0e4);
  for (int i = 0; i < 3; ++i) {
    require_range("plant.water.current.mean_mps[" + std::to_string(i) + "]", water.current.mean_mps[i], -2.0, 2.0);
    require_range("plant.water.current.amplitude_mps[" + std::to_string(i) + "]", water.current.amplitude_mps[i],
                  -2.0, 2.0);
  }
  require_positive("plant.water.current.period_s", water.current.period_s);
  require_non_negative("plant.water.current.noise_sigma_mps", water.current.noise_sigma_mps);
  require_positive("plant.water.current.noise_time_constant_s", water.current.noise_time_constant_s);

  require_non_negative("plant.imu.accel_noise_density_mps2_per_rtHz", imu.accel_noise_density_mps2_per_rtHz);
  require_non_negative("plant.imu.accel_bias_sigma_mps2", imu.accel_bias_sigma_mps2);
  require_non_negative("plant.imu.gyro_noise_density_radps_per_rtHz", imu.gyro_noise_density_radps_per_rtHz);
  require_non_negative("plant.imu.gyro_bias_sigma_radps", imu.gyro_bias_sigma_radps);
  require_range("plant.imu.orientation_noise_rad", imu.orientation_noise_rad, 0.0, 0.5);
}

}  // namespace cdcr::plant
