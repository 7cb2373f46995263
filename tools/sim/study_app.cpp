#include "tools/sim/study_app.hpp"
#include "tools/sim/recording_report.hpp"

#include "services/node.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "controller/controller.hpp"
#include "supervisor/trajectory.hpp"
#include "tools/sim/report.hpp"

namespace cdcr::study {

std::vector<RunSpec> select_runs(const AppOptions& o, const StudySettings& settings) {
  std::vector<std::string> controllers(std::begin(control::kAlgorithms), std::end(control::kAlgorithms));
  std::vector<std::string> trajectories{"circle", "spiral"}, conditions{"water", "air"}, feedbacks{"truth", "estimate"};
  std::vector<double> periods = settings.periods_s;
  if (o.scenario == "paper") conditions = {"air"}, feedbacks = {"truth"}, periods = {0.05};
  if (o.scenario == "headline") conditions = {"water"}, feedbacks = {"truth"}, periods = {0.001};
  if (o.scenario == "rig") conditions = {"water"}, feedbacks = {"estimate"}, periods = {0.001};
  const PlantKind plant = o.plant == "nominal" ? PlantKind::kNominal : PlantKind::kPhysical;
  // The full study on the nominal plant: what it has (check_run refuses the rest, named).
  if (plant == PlantKind::kNominal && o.scenario == "full") conditions = {"air"}, feedbacks = {"truth"};
  if (!o.controllers.empty()) controllers = o.controllers;
  if (!o.trajectories.empty()) trajectories = o.trajectories;
  if (!o.conditions.empty()) conditions = o.conditions;
  if (!o.feedbacks.empty()) feedbacks = o.feedbacks;
  if (!o.periods_s.empty()) periods = o.periods_s;
  std::vector<RunSpec> runs;
  for (const auto& traj : trajectories)
    for (const auto& cond : conditions)
      for (const auto& fb : feedbacks)
        for (double period : periods)
          for (const auto& ctrl : controllers)
            runs.push_back(
                {ctrl, traj, cond == "water", fb == "truth" ? Feedback::kTruth : Feedback::kEstimate, period, plant});
  return runs;
}

namespace {
/// Creates the folder if it is missing (as --out does), then checks it can be written.
void require_writable_directory(const std::filesystem::path& dir, const std::string& what) {
  const std::filesystem::path d = dir.empty() ? std::filesystem::path(".") : dir;
  std::error_code ec;
  std::filesystem::create_directories(d, ec);
  if (!std::filesystem::is_directory(d, ec))
    throw std::invalid_argument(fmt::format("{}: directory {} cannot be created", what, d.string()));
  if (::access(d.c_str(), W_OK) != 0)
    throw std::invalid_argument(fmt::format("{}: directory {} is not writable", what, d.string()));
}

/// The services' exit-code policy (cdcr::run_guarded, config/cli_main.hpp): 2 for std::invalid_argument (bad input), 1 for
/// any other failure, each logged.
int exit_code_of(const std::function<void()>& body) {
  return cdcr::run_guarded("cdcr-sim", [&] {
    body();
    return cdcr::exit_code::kOk;
  });
}

int export_recording(const AppOptions& o) {
  // An unwritable folder or an export over its own input: 2; a recording that does not read, a write
  // that fails: 1.
  return exit_code_of([&] {
    if (o.export_text) {
      require_writable_directory(o.export_text->parent_path(), "--export-text " + o.export_text->string());
      recording::export_text(*o.recording, *o.export_text);
    }
    if (o.export_csv)
      for (const auto& file : recording::export_csv(*o.recording, *o.export_csv)) spdlog::info("wrote {}", file.string());
  });
}

int run_recording(const AppOptions& o, std::ostream& out) {
  if (o.export_text || o.export_csv) return export_recording(o);
  RecordingAnalysis analysis;
  try {
    const StudyConfig config = load_study_config(o.configs);
    analysis = analyse_recording(recording::read_recording(*o.recording), config.study.convergence_band_cm);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  return exit_code_of([&] {
    print_recording_report(out, analysis);
    if (o.json) write_recording_json(*o.json, analysis);
    if (o.out) write_recording_figures(*o.out, analysis);
  });
}
}  // namespace

int run_app(const AppOptions& o, std::ostream& out) {
  if (o.recording) return run_recording(o, out);
  StudyConfig config;
  std::vector<RunSpec> runs;
  try {
    config = load_study_config(o.configs);
    if (o.duration_s) config.study.duration_s = *o.duration_s;
    if (o.literal_start) config.study.literal_start = true;
    if (!o.periods_s.empty()) config.study.periods_s = o.periods_s;
    config.study.validate();
    if (o.plant != "physical" && o.plant != "nominal")
      throw std::invalid_argument(fmt::format("--plant '{}' is not one of physical, nominal", o.plant));
    runs = select_runs(o, config.study);
    // Bad names, waypoint files and output paths fail before any work, as bad input (exit 2).
    for (const auto& r : runs) {
      check_run(r);
      control::make_controller(r.controller);
      supervisor::make_trajectory(r.trajectory, config.study.duration_s);
    }
    if (o.json) require_writable_directory(o.json->parent_path(), "--json " + o.json->string());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  return exit_code_of([&] {
    ClosedLoopStudy study(std::move(config));
    std::vector<RunResult> results;
    const bool keep = o.out.has_value();
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < runs.size(); ++i) {
      results.push_back(study.run(runs[i], keep));
      if (!o.no_progress) {
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const std::string line = fmt::format("[{}/{}] {:<48} mean {:.4f} cm  ({:.1f} s)", i + 1, runs.size(),
                                             runs[i].label(), results.back().metrics.mean_abs_error_cm, elapsed);
        if (o.progress_tty) fmt::print(stderr, "\r{:<100}", line);
        else fmt::print(stderr, "{}\n", line);
      }
    }
    if (!o.no_progress && o.progress_tty) fmt::print(stderr, "\n");
    print_tables(out, results);
    print_paper_comparison(out, results);
    const std::vector<EstimationComparison> estimation = run_estimation_comparison();
    print_estimation(out, estimation);
    if (o.json) write_json(*o.json, results, estimation);
    if (o.out) {
      write_series_and_figures(*o.out, results);
      write_estimation_figures(*o.out, estimation);
    }
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out << fmt::format("\n{} runs in {:.1f} s\n", results.size(), total);
  });
}

}  // namespace cdcr::study
