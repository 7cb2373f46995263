// cdcr-imu-driver: the Xsens MTi on a serial port -> rig/imu_raw(k), one per rig/motor_raw(k)
// (docs/hardware_imu.md).
#include <CLI/CLI.hpp>

#include "hardware/imu_driver/imu_driver_service.hpp"
#include "config/cli_main.hpp"
#include "config/config.hpp"
#include "services/stop_signals.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  CLI::App app{"cdcr-imu-driver: reads an Xsens MTi (MTi-630) over Xbus on a serial port and, for each "
               "rig/motor_raw(k) of the motor bridge, publishes rig/imu_raw(k) with the newest sample (t_s on the "
               "bridge's clock). Reconnects when the device disappears. Configuration: the imu_driver: section "
               "(deploy/config/imu_driver.yaml)."};
  const PrintConfigFlag print_config(app);
  return dds::service_main(app, argc, argv, "cdcr-imu-driver", [&](const dds::NodeOptions& options) {
    const auto config = config::load_service_config<imu_driver::ImuDriverConfig>(options.config_file);
    if (print_config.print_if_asked(config)) return exit_code::kOk;
    dds::setup_logging("imu_driver", options.log_level);
    imu_driver::ImuDriverService service(options, config);
    dds::StopOnSignals stop([&service](int) { service.request_stop(); });
    return service.run();
  });
}
