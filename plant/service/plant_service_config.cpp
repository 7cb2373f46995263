#include "plant/service/plant_service_config.hpp"

#include <algorithm>
#include <cstddef>
#include <stdexcept>
#include <string_view>
#include <type_traits>
#include <utility>

#include <fmt/format.h>

#include "config/archive.hpp"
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

namespace {

// The plant_service: section's keys, declared once (config/archive.hpp), with their bounds. The
// lockstep keys are fields of PlantServiceConfig itself: these views give them their sections.
struct LockstepKeys {
  PlantServiceConfig& c;
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("require", c.require_names,
            "hello needed before cycle 1 (motor_bridge, imu_estimator, supervisor, controller:NAME)");
    a.visit("min_controllers", c.min_controllers, "and at least this many controllers", 0, 16);
    a.visit("ack_timeout_s", c.ack_timeout_s, "s wall: a silent member is dropped, a missing torque replaced by the previous",
            1e-3, 3600.0);
  }
};

struct PlantServiceKeys {
  PlantServiceConfig& c;
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("period_s", c.period_s, "s, one control cycle = one plant step (>= plant.substep_s)", 1e-4, 1.0);
    a.visit("water", c.water, "under water (overrides plant.water.enabled): the paper's condition");
    a.visit("seed", c.seed, "sensor noise and water current", std::uint64_t{0}, std::uint64_t{1} << 62);
    LockstepKeys lockstep{c};
    a.section("lockstep", lockstep, "--clock lockstep only (docs/services.md \"Lockstep\")");
    a.visit("realtime_factor", c.realtime_factor, "--clock wall only: simulated seconds per wall second", 1e-3, 1e3);
    a.visit("pipeline_delay_cycles", c.pipeline_delay_cycles,
            "cycles: bound on the age of the sample behind an applied command (counted beyond)", std::uint64_t{0},
            std::uint64_t{20});
    a.visit("duration_s", c.duration_s, "s simulated; 0 = run until stopped, > 0: exit 0 after it (tests)", 0.0, 1e7);
  }
};

}  // namespace

PlantServiceConfig PlantServiceConfig::from_config(const config::ConfigFile& file) {
  PlantServiceConfig c;
  const config::ConfigSection s = file.section("plant_service");
  PlantServiceKeys keys{c};
  config::read_into(s, keys);
  const std::string require_key = s.section("lockstep").where("require");
  for (const std::string& name : c.require_names) c.require_ids.push_back(service_id_of_name(name, require_key));

  c.plant = config::read_params<plant::PlantParams>(file.section("plant"));
  c.plant.water.enabled = c.water;
  if (c.period_s < c.plant.substep_s)
    throw std::invalid_argument(fmt::format("{}: plant_service.period_s = {} is below plant.substep_s = {}",
                                            file.origin(), c.period_s, c.plant.substep_s));
  return c;
}

std::string PlantServiceConfig::print() const {
  PlantServiceConfig values = *this;   // the keys' view takes the fields it reads, not const
  return config::ConfigPrinter()
      .add("plant_service", PlantServiceKeys{values}, "cdcr-plant (docs/services.md)")
      .add("plant", plant, "the simulated rig (plant/plant_params.hpp)")
      .text();
}

}  // namespace cdcr::plant_service
