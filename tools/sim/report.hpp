#pragma once
/// @file
/// What the study prints and writes: the paper's tables, the --json summary, CSV series and figures.

#include <filesystem>
#include <ostream>
#include <span>

#include "controller/estimation_study.hpp"
#include "tools/sim/closed_loop.hpp"

namespace cdcr::study {

/// The paper's section 4.1 (Figs. 4-5): RBF vs BPNN estimation, one entry per test signal.
struct EstimationComparison {
  const char* signal;  ///< "varying_frequency", "varying_amplitude"
  control::EstimationStudyResult result;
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

/// One CSV per run (samples kept) and, per group, gnuplot PNGs like the paper's Figs. 6-11 (3-D path,
/// errors, control inputs). Throws std::runtime_error if the directory cannot be written or gnuplot fails.
void write_series_and_figures(const std::filesystem::path& dir, std::span<const RunResult> results);

/// Runs gnuplot on a script file; throws std::runtime_error naming the script if it fails or is missing.
void run_gnuplot(const std::filesystem::path& script);

}  // namespace cdcr::study
