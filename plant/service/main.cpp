// cdcr-plant: the simulated rig as a service (docs/services.md).
#include <CLI/CLI.hpp>

#include "plant/service/plant_service.hpp"
#include "config/cli_main.hpp"
#include "config/config.hpp"
#include "services/stop_signals.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  CLI::App app{"cdcr-plant: the simulated rig. Publishes rig/imu_raw, rig/motor_raw, sim/ground_truth and "
               "sim/clock every cycle and applies rig/motor_torque_cmd: on a 1 ms timer (--clock wall) or "
               "once every lockstep member acknowledged the cycle (--clock lockstep). Configuration: the "
               "plant_service: and plant: sections (deploy/config/plant_service.yaml, plant_rig.yaml)."};
  const PrintConfigFlag print_config(app);
  return dds::service_main(app, argc, argv, "cdcr-plant", [&](const dds::NodeOptions& options) {
    const auto config = config::load_service_config<plant_service::PlantServiceConfig>(options.config_file);
    if (print_config.print_if_asked(config)) return exit_code::kOk;
    dds::setup_logging("plant", options.log_level);
    plant_service::PlantService service(options, config);
    dds::StopOnSignals stop([&service](int) { service.request_stop(); });
    return service.run();
  });
}
