#pragma once
/// @file
/// cdcr-motor-bridge's DDS side: rig/motor_raw(k) -> cdcr/motor_state(k); the applied controller's
/// cdcr/cable_cmd(k) -> rig/motor_torque_cmd(k), exactly once per cycle; sim/step_ack in lockstep.
/// The decisions are BridgeLogic's (bridge_logic.hpp).

#include <cstdint>
#include <memory>

#include "motor_bridge/bridge_config.hpp"
#include "services/node.hpp"

namespace cdcr::bridge {

/// One motor bridge. Construct (not real-time safe), then run() on one thread; request_stop() from
/// any thread (or a signal through StopOnSignals) ends run().
class MotorBridgeService {
 public:
  /// Creates the participant and every endpoint. Throws std::invalid_argument / std::runtime_error
  /// as dds::Participant and the endpoints do.
  MotorBridgeService(const dds::NodeOptions& options, const BridgeConfig& config);
  ~MotorBridgeService();
  MotorBridgeService(const MotorBridgeService&) = delete;
  MotorBridgeService& operator=(const MotorBridgeService&) = delete;

  /// Serves until stopped; returns an exit code of cdcr::exit_code (kOk on a requested stop).
  int run();
  /// Thread-safe.
  void request_stop() noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdcr::bridge
