// cdcr-imu-estimator: the tip EKF service (docs/services.md). Logic in imu_estimator.cpp.
#include <cstdio>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "estimator/service/imu_estimator.hpp"
#include "services/config.hpp"
#include "services/stop_signals.hpp"
#include "services/wait_loop.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  CLI::App app{"cdcr-imu-estimator: rig/imu_raw + cdcr/motor_state -> cdcr/tip_state (tip EKF), or "
               "sim/ground_truth + noise (imu_estimator.source: ground_truth). Config sections: "
               "imu_estimator, estimator, model."};
  dds::NodeOptions options;
  try {
    options = dds::NodeOptions::from_environment();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "cdcr-imu-estimator: %s\n", e.what());
    return dds::exit_code::kUsage;
  }
  dds::add_node_options(app, options);
  return dds::run_service_main(app, argc, argv, "cdcr-imu-estimator", [&] {
    dds::setup_logging("imu_estimator", options.log_level);
    const auto config = estimation::ImuEstimatorConfig::from_yaml(
        dds::load_config_file(options.config_file), options.config_file.empty() ? "defaults" : options.config_file);
    estimation::ImuEstimatorService service(options, config);
    dds::StopOnSignals stop(service.loop());
    return service.run();
  });
}
