// cdcr-controller: one tracking controller as a service (docs/services.md). Logic in controller_service.cpp.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "controller/service/controller_service.hpp"
#include "services/config.hpp"
#include "services/stop_signals.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  CLI::App app{"cdcr-controller: tip_state + reference + motor_state -> cable_cmd every control cycle, active "
               "or in shadow (docs/services.md). Config sections: controller_service, controllers, model."};
  dds::NodeOptions options;
  try {
    options = dds::NodeOptions::from_environment();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "cdcr-controller: %s\n", e.what());
    return dds::exit_code::kUsage;
  }
  std::string id;
  std::string algorithm = "fnitsmc";
  app.add_option("--id", id, "controller name; its wire id is controller_id_of(NAME) (default: the algorithm)");
  app.add_option("--algorithm", algorithm, "tsmc, fnitsmc, ann-fnitsmc or pid")
      ->capture_default_str()
      ->check(CLI::IsMember({"tsmc", "fnitsmc", "ann-fnitsmc", "pid"}));
  dds::add_node_options(app, options);
  return dds::run_service_main(app, argc, argv, "cdcr-controller", [&] {
    if (id.empty()) id = algorithm;
    dds::setup_logging("controller:" + id, options.log_level);
    const auto config = control::ControllerServiceConfig::from_yaml(
        dds::load_config_file(options.config_file), options.config_file.empty() ? "defaults" : options.config_file);
    control::ControllerService service(options, id, algorithm, config);
    dds::StopOnSignals stop(service.loop());
    return service.run();
  });
}
