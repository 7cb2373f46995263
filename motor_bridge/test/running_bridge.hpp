#pragma once
// The motor bridge service on its own thread, for the in-process DDS tests.

#include <thread>

#include "motor_bridge/motor_bridge_service.hpp"

namespace cdcr::bridge::test {

class RunningBridge {
 public:
  RunningBridge(const dds::NodeOptions& options, const BridgeConfig& config)
      : service_(options, config), thread_([this] { rc_ = service_.run(); }) {}
  ~RunningBridge() { stop(); }
  RunningBridge(const RunningBridge&) = delete;
  RunningBridge& operator=(const RunningBridge&) = delete;
  /// Stops the service (idempotent) and returns run()'s exit code.
  int stop() {
    if (thread_.joinable()) {
      service_.request_stop();
      thread_.join();
    }
    return rc_;
  }

 private:
  MotorBridgeService service_;
  int rc_ = -1;
  std::thread thread_;
};

}  // namespace cdcr::bridge::test
