#include <yaml-cpp/yaml.h>

#include "config/config.hpp"
#include "estimator/collocated_feedback.hpp"

namespace cdcr::estimation {

CollocatedParams CollocatedParams::from_yaml(const YAML::Node& node) {
  CollocatedParams p;
  const auto s = config::ConfigSection::of(node, "feedback");
  s.read("collocated", p.collocated);
  s.read("correction_time_constant_s", p.correction_time_constant_s);
  s.read("correction_order", p.correction_order);
  s.read("max_mismatch_m", p.max_mismatch_m);
  s.read("orientation_weight", p.orientation_weight);
  using Source = CollocatedParams::AbsoluteSource;
  s.read_choice("absolute_source", p.absolute_source,
                {{"orientation", Source::kOrientation}, {"ekf", Source::kEkf}, {"fused", Source::kFused}});
  s.finish();
  p.validate();
  return p;
}

}  // namespace cdcr::estimation
