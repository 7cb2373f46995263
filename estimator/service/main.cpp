// cdcr-imu-estimator: the tip EKF service (docs/services.md). Logic in imu_estimator.cpp.
#include <CLI/CLI.hpp>

#include "estimator/service/imu_estimator.hpp"
#include "config/cli_main.hpp"
#include "config/config.hpp"
#include "services/stop_signals.hpp"
#include "services/wait_loop.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  CLI::App app{"cdcr-imu-estimator: rig/imu_raw + cdcr/motor_state -> cdcr/tip_state (tip EKF), or "
               "sim/ground_truth + noise (imu_estimator.source: ground_truth). Config sections: "
               "rig, imu_estimator, estimator, feedback, model."};
  const PrintConfigFlag print_config(app);
  return dds::service_main(app, argc, argv, "cdcr-imu-estimator", [&](const dds::NodeOptions& options) {
    const auto config = config::load_service_config<estimation::ImuEstimatorConfig>(options.config_file);
    if (print_config.print_if_asked(config)) return exit_code::kOk;
    dds::setup_logging("imu_estimator", options.log_level);
    estimation::ImuEstimatorService service(options, config);
    dds::StopOnSignals stop(service.loop());
    return service.run();
  });
}
