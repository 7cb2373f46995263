#include <set>
#include <stdexcept>
#include <string>

#include <yaml-cpp/yaml.h>

#include "model/nominal_model.hpp"

namespace cdcr::model {

NominalParams NominalParams::from_yaml(const YAML::Node& node) {
  NominalParams p;
  if (!node || node.IsNull()) return p;
  if (!node.IsMap()) throw std::invalid_argument("model: expected a map of parameters");
  static const std::set<std::string> known{"rest_length_m", "cable_radius_m", "cable_angle_rad",
                                           "bending_stiffness_Nm_per_rad", "axial_stiffness_N_per_m",
                                           "bending_damping_Nms_per_rad", "axial_damping_Ns_per_m",
                                           "moving_mass_kg", "mass_points", "net_weight_N", "motor_inertia_kg_m2",
                                           "motor_viscous_friction_Nms_per_rad", "spool_radius_m"};
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    if (!known.contains(key)) throw std::invalid_argument("model." + key + ": unknown key");
  }
  auto get = [&](const char* key, auto& value) {
    if (node[key]) {
      try {
        value = node[key].as<std::remove_reference_t<decltype(value)>>();
      } catch (const YAML::Exception& e) {
        throw std::invalid_argument(std::string("model.") + key + ": " + e.what());
      }
    }
  };
  get("rest_length_m", p.rest_length_m);
  get("cable_radius_m", p.cable_radius_m);
  if (node["cable_angle_rad"]) {
    const YAML::Node angles = node["cable_angle_rad"];
    if (!angles.IsSequence() || angles.size() != kNumCables)
      throw std::invalid_argument("model.cable_angle_rad: expected a list of 4 angles");
    for (std::size_t i = 0; i < kNumCables; ++i) p.cable_angle_rad[i] = angles[i].as<double>();
  }
  get("bending_stiffness_Nm_per_rad", p.bending_stiffness_Nm_per_rad);
  get("axial_stiffness_N_per_m", p.axial_stiffness_N_per_m);
  get("bending_damping_Nms_per_rad", p.bending_damping_Nms_per_rad);
  get("axial_damping_Ns_per_m", p.axial_damping_Ns_per_m);
  get("moving_mass_kg", p.moving_mass_kg);
  get("mass_points", p.mass_points);
  get("net_weight_N", p.net_weight_N);
  get("motor_inertia_kg_m2", p.motor_inertia_kg_m2);
  get("motor_viscous_friction_Nms_per_rad", p.motor_viscous_friction_Nms_per_rad);
  get("spool_radius_m", p.spool_radius_m);
  p.validate();
  return p;
}

}  // namespace cdcr::model
