#include <yaml-cpp/yaml.h>

#include "config/config.hpp"
#include "model/nominal_model.hpp"

namespace cdcr::model {

NominalParams NominalParams::from_yaml(const YAML::Node& node) {
  NominalParams p;
  const auto s = config::ConfigSection::of(node, "model");
  s.read("rest_length_m", p.rest_length_m);
  s.read("cable_radius_m", p.cable_radius_m);
  s.read("cable_angle_rad", p.cable_angle_rad);
  s.read("bending_stiffness_Nm_per_rad", p.bending_stiffness_Nm_per_rad);
  s.read("axial_stiffness_N_per_m", p.axial_stiffness_N_per_m);
  s.read("bending_damping_Nms_per_rad", p.bending_damping_Nms_per_rad);
  s.read("axial_damping_Ns_per_m", p.axial_damping_Ns_per_m);
  s.read("moving_mass_kg", p.moving_mass_kg);
  s.read("mass_points", p.mass_points);
  s.read("net_weight_N", p.net_weight_N);
  s.read("motor_inertia_kg_m2", p.motor_inertia_kg_m2);
  s.read("motor_viscous_friction_Nms_per_rad", p.motor_viscous_friction_Nms_per_rad);
  s.read("spool_radius_m", p.spool_radius_m);
  s.finish();
  p.validate();
  return p;
}

}  // namespace cdcr::model
