// cdcr-plant: the simulated rig as a service (docs/services.md).
#include <cstdio>
#include <stdexcept>

#include <CLI/CLI.hpp>

#include "plant/service/plant_service.hpp"
#include "services/config.hpp"
#include "services/stop_signals.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  dds::NodeOptions options;
  try {
    options = dds::NodeOptions::from_environment();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "cdcr-plant: %s\n", e.what());
    return dds::exit_code::kUsage;
  }
  CLI::App app{"cdcr-plant: the simulated rig. Publishes rig/imu_raw, rig/motor_raw, sim/ground_truth and "
               "sim/clock every cycle and applies rig/motor_torque_cmd: on a 1 ms timer (--clock wall) or "
               "once every lockstep member acknowledged the cycle (--clock lockstep). Configuration: the "
               "plant_service: and plant: sections (deploy/config/plant_service.yaml, plant_rig.yaml)."};
  dds::add_node_options(app, options);
  return dds::run_service_main(app, argc, argv, "plant", [&] {
    dds::setup_logging("plant", options.log_level);
    const YAML::Node root = dds::load_config_file(options.config_file);
    const plant_service::PlantServiceConfig config = plant_service::PlantServiceConfig::from_yaml(
        root, options.config_file.empty() ? "defaults" : options.config_file);
    plant_service::PlantService service(options, config);
    dds::StopOnSignals stop([&service](int) { service.request_stop(); });
    return service.run();
  });
}
