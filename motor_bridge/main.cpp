// cdcr-motor-bridge: cable tensions of the applied controller -> motor torques (docs/services.md).
#include <CLI/CLI.hpp>

#include "config/cli_main.hpp"
#include "config/config.hpp"
#include "motor_bridge/motor_bridge_service.hpp"
#include "services/stop_signals.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  CLI::App app{"cdcr-motor-bridge: applies the active controller's cable tensions as motor torques "
               "(torque = tension * spool_radius_m / motor_efficiency, within the torque limit), with "
               "switch, fallback to the standby, failsafe hold/ramp and e-stop. Configuration: the "
               "motor_bridge: and model: sections (deploy/config/motor_bridge.yaml)."};
  const PrintConfigFlag print_config(app);
  return dds::service_main(app, argc, argv, "cdcr-motor-bridge", [&](const dds::NodeOptions& options) {
    const auto config = config::load_service_config<bridge::BridgeConfig>(options.config_file);
    if (print_config.print_if_asked(config)) return exit_code::kOk;
    dds::setup_logging("motor_bridge", options.log_level);
    bridge::MotorBridgeService service(options, config);
    dds::StopOnSignals stop([&service](int) { service.request_stop(); });
    return service.run();
  });
}
