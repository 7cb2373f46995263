#pragma once
/// @file
/// The motor bridge's configuration: the `motor_bridge:` section (deploy/config/motor_bridge.yaml)
/// and the nominal model's rest length (the `model:` section) for the encoder -> cable length map.

#include <string>

#include <yaml-cpp/yaml.h>

#include "hardware/innfos/motor_group.hpp"
#include "motor_bridge/bridge_logic.hpp"

namespace cdcr::bridge {

struct BridgeConfig {
  BridgeParams logic;
  double input_timeout_s = 0.05;   ///< lockstep: give up on a cycle this long after motor_raw(k)
  /// "sim": rig/motor_raw in, rig/motor_torque_cmd out (cdcr-plant). "hardware": the INNFOS drives
  /// of `hardware` (wall clock only); the bridge then numbers the cycles itself every period_s and
  /// still publishes rig/motor_raw and rig/motor_torque_cmd (the IMU driver and the recorder read them).
  std::string backend = "sim";
  double period_s = 1e-3;           ///< hardware: the control cycle
  innfos::MotorGroupConfig hardware;
  double rest_length_m = 0.30;     ///< model::NominalParams::rest_length_m: cable length at angle 0

  /// Backend hardware: the estimated share of the 1 Mbit/s CAN bus (behind the ECB gateway too) the
  /// bridge's traffic takes: current setpoints every period_s, three reads per drive every
  /// max(feedback_period_s, period_s), heartbeats and alarm reads (docs/hardware_motors.md, "Bus budget").
  double can_bus_load() const noexcept;

  /// From a configuration root (an empty map: every default). Throws std::invalid_argument naming
  /// "origin: motor_bridge.key", the value and the limit, also for combinations that cannot work
  /// (a pretension whose torque exceeds the limit; backend hardware: a CAN bus load above 0.8).
  static BridgeConfig from_yaml(const YAML::Node& root, const std::string& origin);
};

}  // namespace cdcr::bridge
