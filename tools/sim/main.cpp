// cdcr-sim: the offline reproduction of the paper's study (Tables I and II, Figs. 4-11).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "config/cli_checks.hpp"
#include "services/node.hpp"
#include "tools/sim/study_app.hpp"

int main(int argc, char** argv) {
  cdcr::study::AppOptions opt;
  CLI::App app{"cdcr-sim: closes the loop (plant, sensors, EKF, controller, motors) in one process for each\n"
               "controller and trajectory, and prints the paper's Tables I and II for our runs.\n"
               "Errors are always against the plant's true tip. Exit codes: 0 ok, 1 run failed, 2 bad input."};
  app.add_option("--config", opt.configs,
                 "YAML files with any of the sections plant, model, controllers, estimator, feedback, nominal_plant, "
                 "study; a section "
                 "in a later file replaces an earlier one (presets: deploy/config/*.yaml)")
      ->delimiter(',')->check(CLI::ExistingFile);
  app.add_option("--scenario", opt.scenario,
                 "preset: full (every combination), paper (air, 0.05 s, truth), headline (water, 1 kHz, truth), "
                 "rig (water, 1 kHz, estimate)")
      ->check(CLI::IsMember({"full", "paper", "headline", "rig"}));
  app.add_option("--plant", opt.plant,
                 "physical (default: plant/, the rig's robot or a plant preset via --config) or nominal (the "
                 "controllers' own nominal model with a lumped disturbance, as in the paper's simulation; air "
                 "and truth feedback only)")
      ->check(CLI::IsMember({"physical", "nominal"}));
  app.add_option("--controller", opt.controllers, "subset of tsmc, fnitsmc, ann-fnitsmc, pid")->delimiter(',');
  app.add_option("--trajectory", opt.trajectories, "subset of circle, spiral, or waypoint CSV files")->delimiter(',');
  app.add_option("--condition", opt.conditions, "air and/or water")->delimiter(',')
      ->check(CLI::IsMember({"air", "water"}));
  app.add_option("--feedback", opt.feedbacks, "truth and/or estimate")->delimiter(',')
      ->check(CLI::IsMember({"truth", "estimate"}));
  app.add_option("--period", opt.periods_s, "control periods in s (default: the config's, 0.05 and 0.001)")
      ->delimiter(',')->check(cdcr::cli::kPositive);
  app.add_option("--duration", opt.duration_s, "run length in s (default 5, the paper's)")->check(cdcr::cli::kPositive);
  app.add_flag("--literal-start", opt.literal_start, "start straight at [0, 0, L] as the paper states (28 cm off the circle)");
  app.add_option("--json", opt.json, "write the summary as JSON");
  app.add_option("--out", opt.out, "write CSV time series and PNG figures to this directory");
  app.add_flag("--no-progress", opt.no_progress, "no progress line");
  app.add_option("--recording", opt.recording,
                 "analyse a cdcr-recorder file instead: the distributed run's tracking table per segment (before "
                 "and after each switch or fallback), the switch's command jump, cycles without command and "
                 "deadline misses; --json and --out apply to it")
      ->check(CLI::ExistingFile);
  app.add_option("--export-text", opt.export_text,
                 "with --recording, instead of the report: write the recording (text or MCAP) in the text format "
                 "(one sample a line, the rows a text recorder writes) to this file")
      ->needs("--recording");
  app.add_option("--export-csv", opt.export_csv,
                 "with --recording, instead of the report: one CSV file per topic (header row, then the samples) "
                 "in this folder, for spreadsheets")
      ->needs("--recording");
  std::string level = "info";
  if (const char* env = std::getenv("CDCR_LOG_LEVEL"); env != nullptr && *env != '\0') level = env;   // as the services
  app.add_option("--log-level", level, cdcr::dds::log_level_list())
      ->check(CLI::IsMember(std::vector<std::string>(cdcr::dds::kLogLevels.begin(), cdcr::dds::kLogLevels.end())));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;   // --help is 0; CLI11's own codes (105, 109, ...) would mean nothing here
  }
  try {
    cdcr::dds::setup_logging("sim", level);   // to stderr: stdout carries the tables
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "cdcr-sim: CDCR_LOG_LEVEL: %s\n", e.what());
    return 2;
  }
  opt.progress_tty = isatty(fileno(stderr)) != 0;
  return cdcr::study::run_app(opt, std::cout);
}
