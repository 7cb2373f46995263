// cdcr-imu-estimator: the tip EKF service (docs/services.md). Logic in imu_estimator.cpp.
#include <CLI/CLI.hpp>

#include "estimator/service/imu_estimator.hpp"
#include "config/config.hpp"
#include "services/stop_signals.hpp"
#include "services/wait_loop.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  CLI::App app{"cdcr-imu-estimator: rig/imu_raw + cdcr/motor_state -> cdcr/tip_state (tip EKF), or "
               "sim/ground_truth + noise (imu_estimator.source: ground_truth). Config sections: "
               "imu_estimator, estimator, model."};
  return dds::service_main(app, argc, argv, "cdcr-imu-estimator", [](const dds::NodeOptions& options) {
    dds::setup_logging("imu_estimator", options.log_level);
    estimation::ImuEstimatorService service(
        options, config::load_service_config<estimation::ImuEstimatorConfig>(options.config_file));
    dds::StopOnSignals stop(service.loop());
    return service.run();
  });
}
