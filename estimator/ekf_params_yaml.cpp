#include <array>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include <yaml-cpp/yaml.h>

#include "estimator/tip_ekf.hpp"

namespace cdcr::estimation {

EkfParams EkfParams::from_yaml(const YAML::Node& node) {
  EkfParams p;
  if (!node || node.IsNull()) return p;
  if (!node.IsMap()) throw std::invalid_argument("estimator: expected a map of parameters");
  const std::array<std::pair<std::string_view, double*>, 9> fields{{
      {"accel_noise_density_mps2_rthz", &p.accel_noise_density_mps2_rthz},
      {"accel_bias_random_walk_mps3_rthz", &p.accel_bias_random_walk_mps3_rthz},
      {"orientation_noise_rad", &p.orientation_noise_rad},
      {"cable_length_noise_m", &p.cable_length_noise_m},
      {"spool_radius_m", &p.spool_radius_m},
      {"gate_chi2", &p.gate_chi2},
      {"initial_position_sigma_m", &p.initial_position_sigma_m},
      {"initial_velocity_sigma_mps", &p.initial_velocity_sigma_mps},
      {"initial_bias_sigma_mps2", &p.initial_bias_sigma_mps2},
  }};
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    double* target = nullptr;
    for (const auto& [name, field] : fields) {
      if (name == key) target = field;
    }
    const bool is_int = key == "max_consecutive_gated";
    if (target == nullptr && !is_int) throw std::invalid_argument("estimator." + key + ": unknown key");
    if (!kv.second.IsScalar()) throw std::invalid_argument("estimator." + key + ": expected a number");
    try {
      if (is_int) {
        p.max_consecutive_gated = kv.second.as<int>();
      } else {
        *target = kv.second.as<double>();
      }
    } catch (const YAML::Exception&) {
      throw std::invalid_argument("estimator." + key + " = '" + kv.second.Scalar() + "' is not " +
                                  (is_int ? "an integer" : "a number"));
    }
  }
  p.validate();
  return p;
}

}  // namespace cdcr::estimation
