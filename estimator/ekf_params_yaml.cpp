#include <yaml-cpp/yaml.h>

#include "config/config.hpp"
#include "estimator/tip_ekf.hpp"

namespace cdcr::estimation {

EkfParams EkfParams::from_yaml(const YAML::Node& node) {
  EkfParams p;
  const auto s = config::ConfigSection::of(node, "estimator");
  s.read("accel_noise_density_mps2_rthz", p.accel_noise_density_mps2_rthz);
  s.read("accel_bias_random_walk_mps3_rthz", p.accel_bias_random_walk_mps3_rthz);
  s.read("orientation_noise_rad", p.orientation_noise_rad);
  s.read("cable_length_noise_m", p.cable_length_noise_m);
  s.read("spool_radius_m", p.spool_radius_m);
  s.read("gate_chi2", p.gate_chi2);
  s.read("initial_position_sigma_m", p.initial_position_sigma_m);
  s.read("initial_velocity_sigma_mps", p.initial_velocity_sigma_mps);
  s.read("initial_bias_sigma_mps2", p.initial_bias_sigma_mps2);
  s.read("max_consecutive_gated", p.max_consecutive_gated);
  s.finish();
  p.validate();
  return p;
}

}  // namespace cdcr::estimation
