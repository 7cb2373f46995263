#include "plant/plant_params.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <initializer_list>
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

/// Reads one YAML map: known keys into fields, anything else is an error naming the key.
class Section {
 public:
  Section(const YAML::Node& node, std::string path) : node_(node), path_(std::move(path)) {
    if (present(node_) && !node_.IsMap())
      throw std::invalid_argument(path_ + " must be a map");
  }
  /// A missing key (undefined node) and an empty value (null) both keep the default.
  static bool present(const YAML::Node& n) { return n.IsDefined() && !n.IsNull(); }

  void check_keys(std::initializer_list<const char*> known) const {
    if (!present(node_)) return;
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      bool found = false;
      for (const char* k : known) found = found || key == k;
      if (!found) throw std::invalid_argument("unknown key " + path_ + "." + key);
    }
  }
  YAML::Node child(const char* key) const {
    if (!present(node_)) return YAML::Node(YAML::NodeType::Undefined);
    return node_[key];
  }
  std::string path(const char* key) const { return path_ + "." + key; }

  template <typename T>
  void get(const char* key, T& out) const {
    const YAML::Node n = child(key);
    if (!present(n)) return;
    try {
      out = n.as<T>();
    } catch (const YAML::Exception&) {
      throw std::invalid_argument(path(key) + " has the wrong type (value '" + YAML::Dump(n) + "')");
    }
  }
  void get(const char* key, Vec3& out) const {
    const YAML::Node n = child(key);
    if (!present(n)) return;
    if (!n.IsSequence() || n.size() != 3)
      throw std::invalid_argument(path(key) + " must be a list of 3 numbers");
    for (int i = 0; i < 3; ++i) {
      try {
        out[i] = n[i].as<double>();
      } catch (const YAML::Exception&) {
        throw std::invalid_argument(path(key) + "[" + std::to_string(i) + "] is not a number");
      }
    }
  }
  void get(const char* key, EncoderLocation& out) const {
    std::string s;
    const YAML::Node n = child(key);
    if (!present(n)) return;
    get(key, s);
    if (s == "output") out = EncoderLocation::kOutput;
    else if (s == "motor") out = EncoderLocation::kMotor;
    else throw std::invalid_argument(path(key) + " = '" + s + "' is not one of: output, motor");
  }

 private:
  YAML::Node node_;
  std::string path_;
};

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

PlantParams PlantParams::from_yaml(const YAML::Node& plant_section) {
  PlantParams p;
  const Section top(plant_section, "plant");
  top.check_keys({"substep_s", "gravity_mps2", "rod", "disks", "springs", "cables", "motors", "water", "imu"});
  top.get("substep_s", p.substep_s);
  top.get("gravity_mps2", p.gravity_mps2);

  const Section rod(top.child("rod"), "plant.rod");
  rod.check_keys({"length_m", "diameter_m", "youngs_modulus_Pa", "shear_modulus_Pa", "density_kg_per_m3",
                  "shear_coefficient", "damping_ratio"});
  rod.get("length_m", p.rod.length_m);
  rod.get("diameter_m", p.rod.diameter_m);
  rod.get("youngs_modulus_Pa", p.rod.youngs_modulus_Pa);
  rod.get("shear_modulus_Pa", p.rod.shear_modulus_Pa);
  rod.get("density_kg_per_m3", p.rod.density_kg_per_m3);
  rod.get("shear_coefficient", p.rod.shear_coefficient);
  rod.get("damping_ratio", p.rod.damping_ratio);

  const Section disks(top.child("disks"), "plant.disks");
  disks.check_keys({"count", "diameter_m", "thickness_m", "density_kg_per_m3"});
  disks.get("count", p.disks.count);
  disks.get("diameter_m", p.disks.diameter_m);
  disks.get("thickness_m", p.disks.thickness_m);
  disks.get("density_kg_per_m3", p.disks.density_kg_per_m3);

  const Section springs(top.child("springs"), "plant.springs");
  springs.check_keys({"enabled", "per_gap", "radius_m", "first_angle_rad", "stiffness_N_per_m", "damping_Ns_per_m",
                      "solid_length_fraction", "contact_stiffness_N_per_m", "clamped", "wire_diameter_m",
                      "mean_coil_diameter_m", "active_coils", "wire_youngs_modulus_Pa", "wire_shear_modulus_Pa"});
  springs.get("enabled", p.springs.enabled);
  springs.get("per_gap", p.springs.per_gap);
  springs.get("radius_m", p.springs.radius_m);
  springs.get("first_angle_rad", p.springs.first_angle_rad);
  springs.get("stiffness_N_per_m", p.springs.stiffness_N_per_m);
  springs.get("damping_Ns_per_m", p.springs.damping_Ns_per_m);
  springs.get("solid_length_fraction", p.springs.solid_length_fraction);
  springs.get("contact_stiffness_N_per_m", p.springs.contact_stiffness_N_per_m);
  springs.get("clamped", p.springs.clamped);
  springs.get("wire_diameter_m", p.springs.wire_diameter_m);
  springs.get("mean_coil_diameter_m", p.springs.mean_coil_diameter_m);
  springs.get("active_coils", p.springs.active_coils);
  springs.get("wire_youngs_modulus_Pa", p.springs.wire_youngs_modulus_Pa);
  springs.get("wire_shear_modulus_Pa", p.springs.wire_shear_modulus_Pa);

  const Section cables(top.child("cables"), "plant.cables");
  cables.check_keys({"hole_radius_m", "axial_stiffness_N", "damping_Ns_per_m", "rest_length_offset_m",
                     "friction_enabled", "friction_coefficient", "friction_smoothing_speed_mps"});
  cables.get("hole_radius_m", p.cables.hole_radius_m);
  cables.get("axial_stiffness_N", p.cables.axial_stiffness_N);
  cables.get("damping_Ns_per_m", p.cables.damping_Ns_per_m);
  cables.get("rest_length_offset_m", p.cables.rest_length_offset_m);
  cables.get("friction_enabled", p.cables.friction_enabled);
  cables.get("friction_coefficient", p.cables.friction_coefficient);
  cables.get("friction_smoothing_speed_mps", p.cables.friction_smoothing_speed_mps);

  const Section motors(top.child("motors"), "plant.motors");
  motors.check_keys({"torque_limit_Nm", "no_load_speed_radps", "gear_ratio", "spool_radius_m", "output_inertia_kg_m2",
                     "torque_time_constant_s", "coulomb_friction_Nm", "friction_smoothing_radps",
                     "viscous_friction_Nms_per_rad", "encoder_bits", "encoder_location", "torque_noise_Nm",
                     "speed_noise_radps"});
  motors.get("torque_limit_Nm", p.motors.torque_limit_Nm);
  motors.get("no_load_speed_radps", p.motors.no_load_speed_radps);
  motors.get("gear_ratio", p.motors.gear_ratio);
  motors.get("spool_radius_m", p.motors.spool_radius_m);
  motors.get("output_inertia_kg_m2", p.motors.output_inertia_kg_m2);
  motors.get("torque_time_constant_s", p.motors.torque_time_constant_s);
  motors.get("coulomb_friction_Nm", p.motors.coulomb_friction_Nm);
  motors.get("friction_smoothing_radps", p.motors.friction_smoothing_radps);
  motors.get("viscous_friction_Nms_per_rad", p.motors.viscous_friction_Nms_per_rad);
  motors.get("encoder_bits", p.motors.encoder_bits);
  motors.get("encoder_location", p.motors.encoder_location);
  motors.get("torque_noise_Nm", p.motors.torque_noise_Nm);
  motors.get("speed_noise_radps", p.motors.speed_noise_radps);

  const Section water(top.child("water"), "plant.water");
  water.check_keys({"enabled", "density_kg_per_m3", "disk_axial_drag_coefficient", "disk_lateral_drag_coefficient",
                    "rod_drag_coefficient", "lateral_added_mass_coefficient", "axial_added_mass_coefficient",
                    "rocking_added_inertia_coefficient", "rocking_drag_coefficient", "linear_drag_enabled",
                    "kinematic_viscosity_m2_per_s", "linear_drag_reference_frequency_radps", "current"});
  water.get("enabled", p.water.enabled);
  water.get("density_kg_per_m3", p.water.density_kg_per_m3);
  water.get("disk_axial_drag_coefficient", p.water.disk_axial_drag_coefficient);
  water.get("disk_lateral_drag_coefficient", p.water.disk_lateral_drag_coefficient);
  water.get("rod_drag_coefficient", p.water.rod_drag_coefficient);
  water.get("lateral_added_mass_coefficient", p.water.lateral_added_mass_coefficient);
  water.get("axial_added_mass_coefficient", p.water.axial_added_mass_coefficient);
  water.get("rocking_added_inertia_coefficient", p.water.rocking_added_inertia_coefficient);
  water.get("rocking_drag_coefficient", p.water.rocking_drag_coefficient);
  water.get("linear_drag_enabled", p.water.linear_drag_enabled);
  water.get("kinematic_viscosity_m2_per_s", p.water.kinematic_viscosity_m2_per_s);
  water.get("linear_drag_reference_frequency_radps", p.water.linear_drag_reference_frequency_radps);

  const Section current(water.child("current"), "plant.water.current");
  current.check_keys({"mean_mps", "amplitude_mps", "period_s", "noise_sigma_mps", "noise_time_constant_s"});
  current.get("mean_mps", p.water.current.mean_mps);
  current.get("amplitude_mps", p.water.current.amplitude_mps);
  current.get("period_s", p.water.current.period_s);
  current.get("noise_sigma_mps", p.water.current.noise_sigma_mps);
  current.get("noise_time_constant_s", p.water.current.noise_time_constant_s);

  const Section imu(top.child("imu"), "plant.imu");
  imu.check_keys({"accel_noise_density_mps2_per_rtHz", "accel_bias_sigma_mps2", "gyro_noise_density_radps_per_rtHz",
                  "gyro_bias_sigma_radps", "orientation_noise_rad"});
  imu.get("accel_noise_density_mps2_per_rtHz", p.imu.accel_noise_density_mps2_per_rtHz);
  imu.get("accel_bias_sigma_mps2", p.imu.accel_bias_sigma_mps2);
  imu.get("gyro_noise_density_radps_per_rtHz", p.imu.gyro_noise_density_radps_per_rtHz);
  imu.get("gyro_bias_sigma_radps", p.imu.gyro_bias_sigma_radps);
  imu.get("orientation_noise_rad", p.imu.orientation_noise_rad);

  p.validate();
  return p;
}

}  // namespace cdcr::plant
