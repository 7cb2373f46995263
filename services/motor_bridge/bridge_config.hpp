#pragma once
/// @file
/// The motor bridge's configuration: the `motor_bridge:` section (deploy/config/motor_bridge.yaml)
/// and the nominal model's rest length (the `model:` section) for the encoder -> cable length map.

#include <string>

#include <yaml-cpp/yaml.h>

#include "services/motor_bridge/bridge_logic.hpp"

namespace cdcr::bridge {

struct BridgeConfig {
  BridgeParams logic;
  double input_timeout_s = 0.05;   ///< lockstep: give up on a cycle this long after motor_raw(k)
  std::string backend = "sim";     ///< only "sim" for now (the hardware driver comes later)
  double rest_length_m = 0.30;     ///< model::NominalParams::rest_length_m: cable length at angle 0

  /// From a configuration root (an empty map: every default). Throws std::invalid_argument naming
  /// "origin: motor_bridge.key", the value and the limit, also for combinations that cannot work
  /// (a pretension whose torque exceeds the limit).
  static BridgeConfig from_yaml(const YAML::Node& root, const std::string& origin);
};

}  // namespace cdcr::bridge
