#pragma once
/// @file
/// The paper's tracking figures (Tables I-III) plus convergence time and the control's total variation.

#include <span>

#include "model/types.hpp"

namespace cdcr::study {

struct TrackingMetrics {
  double mean_abs_error_cm = 0;   ///< mean of |a_d - a| (Euclidean norm per sample)
  double peak_error_cm = 0;       ///< max of |a_d - a|
  double variance_cm2 = 0;        ///< variance of |a_d - a|
  double rms_error_cm = 0;        ///< sqrt(mean(|a_d - a|^2))
  double convergence_time_s = 0;  ///< first time after which |a_d - a| stays inside the band; NaN if never
  double start_error_cm = 0;      ///< |a_d - a| of the first sample: how far off the controller took over
  /// First time |a_d - a| is inside the band (NaN if never). Unlike convergence_time_s the error may
  /// leave the band again afterwards: the peak after it shows by how much.
  double band_reached_s = 0;
  /// Mean and peak of |a_d - a| from band_reached_s on (NaN if never): the paper's errors are those of
  /// a converged loop, the whole-run mean also holds the start's transient.
  double converged_mean_error_cm = 0;
  double converged_peak_error_cm = 0;
  double control_tv_N = 0;        ///< sum over control updates of the 1-norm of the tension change
};

/// error_cm[k] sampled at t_s[k]; tensions_N: one entry per control update, in order.
TrackingMetrics compute_metrics(std::span<const double> t_s, std::span<const double> error_cm,
                                std::span<const Vec4> tensions_N, double convergence_band_cm);

}  // namespace cdcr::study
