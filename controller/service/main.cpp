// cdcr-controller: one tracking controller as a service (docs/services.md). Logic in controller_service.cpp.
#include <string>

#include <CLI/CLI.hpp>

#include "controller/service/controller_service.hpp"
#include "config/cli_main.hpp"
#include "config/config.hpp"
#include "services/stop_signals.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  CLI::App app{"cdcr-controller: tip_state + reference + motor_state -> cable_cmd every control cycle, active "
               "or in shadow (docs/services.md). Config sections: controller_service, controllers, model."};
  std::string id;
  std::string algorithm = "fnitsmc";
  app.add_option("--id", id, "controller name; its wire id is controller_id_of(NAME) (default: the algorithm)");
  app.add_option("--algorithm", algorithm, "tsmc, fnitsmc, ann-fnitsmc or pid")
      ->capture_default_str()
      ->check(CLI::IsMember({"tsmc", "fnitsmc", "ann-fnitsmc", "pid"}));
  const PrintConfigFlag print_config(app);
  return dds::service_main(app, argc, argv, "cdcr-controller", [&](const dds::NodeOptions& options) {
    const auto config = config::load_service_config<control::ControllerServiceConfig>(options.config_file);
    if (print_config.print_if_asked(config)) return exit_code::kOk;
    if (id.empty()) id = algorithm;
    dds::setup_logging("controller:" + id, options.log_level);
    control::ControllerService service(options, id, algorithm, config);
    dds::StopOnSignals stop(service.loop());
    return service.run();
  });
}
