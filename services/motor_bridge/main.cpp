// cdcr-motor-bridge: cable tensions of the applied controller -> motor torques (docs/services.md).
#include <cstdio>
#include <stdexcept>

#include <CLI/CLI.hpp>

#include "services/config.hpp"
#include "services/motor_bridge/motor_bridge_service.hpp"
#include "services/stop_signals.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  dds::NodeOptions options;
  try {
    options = dds::NodeOptions::from_environment();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "cdcr-motor-bridge: %s\n", e.what());
    return dds::exit_code::kUsage;
  }
  CLI::App app{"cdcr-motor-bridge: applies the active controller's cable tensions as motor torques "
               "(torque = tension * spool_radius_m / motor_efficiency, within the torque limit), with "
               "switch, fallback to the standby, failsafe hold/ramp and e-stop. Configuration: the "
               "motor_bridge: and model: sections (deploy/config/motor_bridge.yaml)."};
  dds::add_node_options(app, options);
  return dds::run_service_main(app, argc, argv, "motor_bridge", [&] {
    dds::setup_logging("motor_bridge", options.log_level);
    const YAML::Node root = dds::load_config_file(options.config_file);
    const bridge::BridgeConfig config =
        bridge::BridgeConfig::from_yaml(root, options.config_file.empty() ? "defaults" : options.config_file);
    bridge::MotorBridgeService service(options, config);
    dds::StopOnSignals stop([&service](int) { service.request_stop(); });
    return service.run();
  });
}
