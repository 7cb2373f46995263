#pragma once
/// @file
/// cdcr-sim's work, apart from flag parsing, so that tests can run it.

#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "tools/sim/closed_loop.hpp"

namespace cdcr::study {

struct AppOptions {
  std::vector<std::filesystem::path> configs;
  std::string scenario = "full";
  /// physical (plant/) or nominal (the controllers' own model, tools/sim/nominal_plant.hpp): the
  /// nominal plant's default conditions are air and truth feedback, the only ones it has.
  std::string plant = "physical";
  std::vector<std::string> controllers, trajectories, conditions, feedbacks;
  std::vector<double> periods_s;
  std::optional<double> duration_s;
  bool literal_start = false;
  std::optional<std::filesystem::path> json, out;
  /// Analyse a cdcr-recorder file instead of running the study (the distributed run's tables).
  std::optional<std::filesystem::path> recording;
  /// With `recording`, instead of the report: the recording in the text format (one file) and/or as
  /// one CSV file per topic (a folder).
  std::optional<std::filesystem::path> export_text, export_csv;
  bool no_progress = false;
  bool progress_tty = false;
};

/// The runs a set of options selects, in table order.
std::vector<RunSpec> select_runs(const AppOptions& options, const StudySettings& settings);

/// Runs the study, prints the tables; returns the process exit code (0 ok, 1 failure, 2 bad input).
int run_app(const AppOptions& options, std::ostream& out);

}  // namespace cdcr::study
