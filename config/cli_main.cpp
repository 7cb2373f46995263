#include "config/cli_main.hpp"

#include <cstdio>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

namespace cdcr {

int run_guarded(std::string_view name, const std::function<int()>& body) {
  try {
    return body();
  } catch (const std::invalid_argument& e) {
    spdlog::error("{}: {}", name, e.what());
    return exit_code::kUsage;
  } catch (const std::exception& e) {
    spdlog::error("{}: {}", name, e.what());
    return exit_code::kRuntimeError;
  }
}

int run_cli_main(CLI::App& app, int argc, char** argv, std::string_view name, const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e) == 0 ? exit_code::kOk : exit_code::kUsage;
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e) == 0 ? exit_code::kOk : exit_code::kUsage;
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return exit_code::kUsage;
  } catch (const std::invalid_argument& e) {   // from a parse callback (e.g. --clock)
    std::fprintf(stderr, "%s: %s\n", std::string(name).c_str(), e.what());
    return exit_code::kUsage;
  }
  return run_guarded(name, body);
}

PrintConfigFlag::PrintConfigFlag(CLI::App& app) {
  app.add_flag("--print-config", asked_,
               "print the configuration this would run with (the --config file's sections it reads, or the "
               "defaults), each key documented, and exit");
}

}  // namespace cdcr
