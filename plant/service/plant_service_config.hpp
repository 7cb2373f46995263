#pragma once
/// @file
/// cdcr-plant's configuration: its own `plant_service:` section (deploy/config/plant_service.yaml)
/// and the rig's `plant:` section (plant::PlantParams, deploy/config/plant_rig.yaml).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "plant/plant_params.hpp"

namespace cdcr::config { class ConfigFile; }

namespace cdcr::plant_service {

struct PlantServiceConfig {
  double period_s = 1e-3;          ///< control cycle = one plant step
  bool water = true;               ///< overrides plant.water.enabled (the paper's condition is under water)
  std::uint64_t seed = 1;          ///< sensor noise and current
  /// lockstep.require: service names (motor_bridge, imu_estimator, supervisor, or controller:NAME).
  std::vector<std::string> require_names{"motor_bridge", "imu_estimator", "supervisor"};
  std::vector<std::uint32_t> require_ids;   ///< the same as wire ids (filled by from_config)
  int min_controllers = 1;         ///< lockstep.min_controllers
  double ack_timeout_s = 2.0;      ///< lockstep.ack_timeout_s, wall time
  double realtime_factor = 1.0;    ///< wall mode: simulated seconds per wall second
  /// The loop's documented bound on the age of the sample behind an applied command, in cycles
  /// (the controllers' and the bridge's stand-ins go back at most 2). Steps beyond it are counted.
  std::uint64_t pipeline_delay_cycles = 2;
  double duration_s = 0.0;         ///< simulated time after which the plant exits 0; 0 = forever
  plant::PlantParams plant;        ///< `plant:` section, water.enabled = water

  /// From a configuration file (one without these sections gives every default). Throws
  /// std::invalid_argument naming "origin: plant_service.key", the value and the limit (or the plant's own key).
  static PlantServiceConfig from_config(const config::ConfigFile& file);
  /// Every section it reads (plant_service:, plant:) as YAML, each key with its documentation: the
  /// values in use (--print-config). plant.water.enabled is printed as in use (= water).
  std::string print() const;
};

/// NAME of a lockstep member "controller:NAME"; empty for any other member name.
std::string_view controller_of_member(std::string_view member) noexcept;
/// motor_bridge -> SERVICE_ID_MOTOR_BRIDGE, imu_estimator, supervisor; controller:NAME ->
/// controller_id_of(NAME). Throws std::invalid_argument naming `where` for anything else.
std::uint32_t service_id_of_name(const std::string& name, const std::string& where);

}  // namespace cdcr::plant_service
