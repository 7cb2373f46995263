#pragma once
/// @file
/// What the study prints and writes: the paper's tables, the --json summary, CSV series and figures.

#include <filesystem>
#include <ostream>
#include <span>

#include "tools/sim/estimation_study.hpp"
#include "tools/sim/closed_loop.hpp"

namespace cdcr::study {

/// The paper's section 4.1 (Figs. 4-5): RBF vs BPNN estimation, one entry per test signal.
struct EstimationComparison {
  const char* signal;  ///< "varying_frequency", "varying_amplitude"
  EstimationStudyResult result;
};
std::vector<EstimationComparison> run_estimation_comparison();
void print_estimation(std::ostream& os, std::span<const EstimationComparison> runs);
/// CSV + PNG per signal (truth, both estimates, both errors), like Figs. 4-5.
void write_estimation_figures(const std::filesystem::path& dir, std::span<const EstimationComparison> runs);

/// Tables I and II (one block per trajectory, condition, feedback and period), controllers as columns.
void print_tables(std::ostream& os, std::span<const RunResult> results);

/// The paper's Tables I-II means (section 4.2-4.3) beside ours, one block per setting (plant, condition,
/// feedback, period) that ran the circle or the spiral with TSMC, FNITSMC or ANN-FNITSMC; the title says
/// whether the setting is the paper's (air, truth, 0.05 s) and whether the plant is the controllers' model.
void print_paper_comparison(std::ostream& os, std::span<const RunResult> results);

/// The paper's mean absolute error (cm) for a trajectory (circle, spiral) and controller (tsmc,
/// fnitsmc, ann-fnitsmc); NaN for anything else.
double paper_mean_error_cm(std::string_view trajectory, std::string_view controller) noexcept;

/// {"runs": [{controller, trajectory, condition, feedback, period_s, mean_abs_error_cm, ...}]}.
void write_json(const std::filesystem::path& file, std::span<const RunResult> results,
                std::span<const EstimationComparison> estimation);

/// One CSV per run (samples kept) and, per group, gnuplot PNGs like the paper's Figs. 6-11 (path,
/// errors, control inputs). Throws std::runtime_error if the directory cannot be written or gnuplot fails.
void write_series_and_figures(const std::filesystem::path& dir, std::span<const RunResult> results);

/// The samples as CSV (t_s, desired, true and feedback tip in cm, error, commanded and true tensions,
/// task force, NN estimate). Throws std::runtime_error naming the file if it cannot be written.
void write_series_csv(const std::filesystem::path& file, std::span<const Sample> samples);

/// `text` as a gnuplot single-quoted string: ' doubled, control characters dropped, so no text from a
/// recording, a flag or a file name can end the string and run a command.
std::string gp_quote(std::string_view text);

/// The figure colour of a controller, the same in every figure: by its algorithm (tsmc, fnitsmc,
/// ann-fnitsmc, pid), also for an instance name that starts with one (fnitsmc-a, ann-b: "ann" is
/// ANN-FNITSMC); grey for anything else.
std::string_view controller_colour(std::string_view controller) noexcept;

/// One line of a figure set: `label`'s samples in `csv` (write_series_and_figures' columns),
/// optionally only those with t_s in [t_from_s, t_to_s).
struct FigureCurve {
  std::string label;
  std::string csv;
  std::string colour;
  double t_from_s = -1e300, t_to_s = 1e300;
};
/// What happened at a time (a switch, a fallback): a vertical line with its text in the time plots.
struct FigureMarker {
  double t_s = 0;
  std::string text;
};
/// <base>_path.png (the x-y projection with equal axes beside the 3-D view), <base>_error.png,
/// <base>_control.png, titled `title`; the desired path (from the first curve's file) as a solid black
/// line, the legend once per figure. Throws as run_gnuplot.
void write_figures(const std::filesystem::path& dir, const std::string& base, const std::string& title,
                   const std::vector<FigureCurve>& curves, const std::vector<FigureMarker>& markers);

/// Runs gnuplot on a script file; throws std::runtime_error naming the script if it fails or is missing.
void run_gnuplot(const std::filesystem::path& script);

}  // namespace cdcr::study
