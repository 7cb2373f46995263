#include "plant/service/plant_service_config.hpp"

#include <stdexcept>

#include <fmt/format.h>

#include "config/config.hpp"
#include "services/node.hpp"

namespace cdcr::plant_service {

std::string_view controller_of_member(std::string_view member) noexcept {
  constexpr std::string_view kPrefix = "controller:";
  return member.size() > kPrefix.size() && member.starts_with(kPrefix) ? member.substr(kPrefix.size())
                                                                       : std::string_view{};
}

std::uint32_t service_id_of_name(const std::string& name, const std::string& where) {
  if (name == "motor_bridge") return msg::SERVICE_ID_MOTOR_BRIDGE;
  if (name == "imu_estimator") return msg::SERVICE_ID_IMU_ESTIMATOR;
  if (name == "supervisor") return msg::SERVICE_ID_SUPERVISOR;
  if (const std::string_view controller = controller_of_member(name); !controller.empty())
    return dds::controller_id_of(controller);
  throw std::invalid_argument(fmt::format(
      "{}: '{}' is not a lockstep member (motor_bridge, imu_estimator, supervisor or controller:NAME)", where, name));
}

PlantServiceConfig PlantServiceConfig::from_yaml(const YAML::Node& root, const std::string& origin) {
  const config::ConfigSection s(root, "plant_service", origin);
  s.allow_only({"period_s", "water", "seed", "lockstep", "realtime_factor", "pipeline_delay_cycles", "duration_s"});
  PlantServiceConfig c;
  c.period_s = s.number("period_s", c.period_s, 1e-4, 1.0);
  c.water = s.flag("water", c.water);
  c.seed = static_cast<std::uint64_t>(s.integer("seed", static_cast<long long>(c.seed), 0, (1LL << 62)));
  c.realtime_factor = s.number("realtime_factor", c.realtime_factor, 1e-3, 1e3);
  c.pipeline_delay_cycles = static_cast<std::uint64_t>(
      s.integer("pipeline_delay_cycles", static_cast<long long>(c.pipeline_delay_cycles), 0, 20));
  c.duration_s = s.number("duration_s", c.duration_s, 0.0, 1e7);

  YAML::Node wrapper(YAML::NodeType::Map);
  if (s.has("lockstep")) wrapper["plant_service.lockstep"] = s.node("lockstep");
  const config::ConfigSection l(wrapper, "plant_service.lockstep", origin);
  l.allow_only({"require", "min_controllers", "ack_timeout_s"});
  c.min_controllers = static_cast<int>(l.integer("min_controllers", c.min_controllers, 0, 16));
  c.ack_timeout_s = l.number("ack_timeout_s", c.ack_timeout_s, 1e-3, 3600.0);
  if (l.has("require")) {
    const YAML::Node list = l.node("require");
    if (!list.IsSequence() && !list.IsNull())
      throw std::invalid_argument(fmt::format("{} must be a list of service names", l.where("require")));
    c.require_names.clear();
    if (list.IsSequence())
      for (const auto& item : list) c.require_names.push_back(item.as<std::string>());
  }
  for (const std::string& name : c.require_names) c.require_ids.push_back(service_id_of_name(name, l.where("require")));

  const YAML::Node plant_section = root && root.IsMap() ? root["plant"] : YAML::Node();
  c.plant = config::in_file(origin, [&] { return plant::PlantParams::from_yaml(plant_section); });
  c.plant.water.enabled = c.water;
  if (c.period_s < c.plant.substep_s)
    throw std::invalid_argument(fmt::format("{}: plant_service.period_s = {} is below plant.substep_s = {}", origin,
                                            c.period_s, c.plant.substep_s));
  return c;
}

}  // namespace cdcr::plant_service
