#pragma once
/// @file
/// The paper's section 4.1 (Figs. 4-5): online estimation of a time-varying signal by the RBF network
/// with its error-driven adaptive law (the controller's, controller/rbf_network.hpp), against a
/// back-propagation network of similar size. The offline study tool prints and plots the result.
///
/// Set-up (the paper prints neither its signals nor its inputs; ours): both networks see the same
/// input x_k = [y_{k-1}; y_dot_{k-1} / w_ref] (the last measured sample and its backward-difference
/// rate, scaled by w_ref = 2 pi 0.5 rad/s so both lie in about [-1.5, 1.5]) and estimate y_k. The
/// estimate is made before y_k is seen; then y_k drives the adaptation. Because the signal's frequency
/// or amplitude drifts, the map x -> y keeps changing and the networks must keep learning.

#include <vector>

namespace cdcr::study {

enum class StudySignal {
  /// y = sin(phi(t)), phi = 2 pi (0.1 t + 0.01 t^2): instantaneous frequency 0.1 + 0.02 t Hz (0.1 to 0.9 Hz over 40 s).
  kVaryingFrequency,
  /// y = (1 + 0.5 sin(2 pi 0.05 t)) sin(2 pi 0.5 t): amplitude between 0.5 and 1.5, 20 s period.
  kVaryingAmplitude,
};

struct EstimationStudyParams {
  double duration_s = 40.0;
  double dt_s = 0.01;          ///< sampling period
  double warmup_s = 10.0;      ///< excluded from the error bands
  double band_quantile = 0.95; ///< the band is this quantile of |error| after the warm-up
  // RBF: 7 nodes, the controller's network: centres on the paper's pattern (every input coordinate
  // at -1.5 .. 1.5) and the paper's width 10.
  double rbf_width = 10.0;
  /// W_dot = eta h e (e = y - y_hat), forward Euler at dt_s. Per-sample step eta dt = 0.2; discrete
  /// stability needs eta dt ||h||^2 < 2, i.e. eta < 29 here.
  double rbf_eta = 20.0;
  // BPNN: 2 inputs, 7 sigmoid hidden nodes, linear output.
  /// Per-sample gradient step on 1/2 e^2: the same step as the RBF (0.2), so the comparison is at equal
  /// adaptation rate. Tuned separately (0.5 or 1.0, its best of 0.05 .. 5) the BPNN matches or beats
  /// the RBF on these signals: the test prints that comparison too.
  double bpnn_learning_rate = 0.2;
};

struct EstimationStudyResult {
  std::vector<double> t_s, truth, rbf_estimate, bpnn_estimate;
  double rbf_band = 0.0;   ///< quantile of |y - y_hat_rbf| after the warm-up
  double bpnn_band = 0.0;
};

/// The test signal at time t_s.
double study_signal(StudySignal signal, double t_s) noexcept;

/// Not real-time safe (returns the whole series). Throws std::invalid_argument for a non-positive
/// duration, dt or rate, or a warm-up not shorter than the duration.
EstimationStudyResult run_estimation_study(StudySignal signal, const EstimationStudyParams& params = {});

}  // namespace cdcr::study
