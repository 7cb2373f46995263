#include <stdexcept>
#include <string>

#include <yaml-cpp/yaml.h>

#include "estimator/collocated_feedback.hpp"

namespace cdcr::estimation {

CollocatedParams CollocatedParams::from_yaml(const YAML::Node& node) {
  CollocatedParams p;
  if (!node || node.IsNull()) return p;
  if (!node.IsMap()) throw std::invalid_argument("feedback: expected a map of parameters");
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    if (!kv.second.IsScalar()) throw std::invalid_argument("feedback." + key + ": expected a scalar");
    const std::string& text = kv.second.Scalar();
    try {
      if (key == "collocated") p.collocated = kv.second.as<bool>();
      else if (key == "correction_time_constant_s") p.correction_time_constant_s = kv.second.as<double>();
      else if (key == "correction_order") p.correction_order = kv.second.as<int>();
      else if (key == "max_mismatch_m") p.max_mismatch_m = kv.second.as<double>();
      else if (key == "orientation_weight") p.orientation_weight = kv.second.as<double>();
      else if (key == "absolute_source") {
        if (text == "orientation") p.absolute_source = CollocatedParams::AbsoluteSource::kOrientation;
        else if (text == "ekf") p.absolute_source = CollocatedParams::AbsoluteSource::kEkf;
        else if (text == "fused") p.absolute_source = CollocatedParams::AbsoluteSource::kFused;
        else throw std::invalid_argument("feedback.absolute_source = '" + text + "' must be orientation, ekf or fused");
      }
      else throw std::invalid_argument("feedback." + key + ": unknown key");
    } catch (const YAML::Exception&) {
      throw std::invalid_argument("feedback." + key + " = '" + text + "' is not " +
                                  (key == "collocated" ? "true or false" : key == "correction_order" ? "an integer" : "a number"));
    }
  }
  p.validate();
  return p;
}

}  // namespace cdcr::estimation
