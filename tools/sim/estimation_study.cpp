#include "tools/sim/estimation_study.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "tools/sim/bpnn.hpp"
#include "controller/rbf_network.hpp"

namespace cdcr::study {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kRateScale_radps = kTwoPi * 0.5;  // w_ref
constexpr int kNodes = 7;

double quantile_of_abs(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  for (double& v : values) v = std::abs(v);
  const auto k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

}  // namespace

double study_signal(StudySignal signal, double t) noexcept {
  switch (signal) {
    case StudySignal::kVaryingFrequency: return std::sin(kTwoPi * (0.1 * t + 0.01 * t * t));
    case StudySignal::kVaryingAmplitude: return (1.0 + 0.5 * std::sin(kTwoPi * 0.05 * t)) * std::sin(kTwoPi * 0.5 * t);
  }
  return 0.0;
}

EstimationStudyResult run_estimation_study(StudySignal signal, const EstimationStudyParams& p) {
  if (!(p.duration_s > 0.0) || !(p.dt_s > 0.0) || !(p.warmup_s >= 0.0) || !(p.warmup_s < p.duration_s))
    throw std::invalid_argument("estimation study: need duration_s > warmup_s >= 0 and dt_s > 0 (duration_s = " +
                                std::to_string(p.duration_s) + ", warmup_s = " + std::to_string(p.warmup_s) +
                                ", dt_s = " + std::to_string(p.dt_s) + ")");
  if (!(p.rbf_width > 0.0) || !(p.rbf_eta > 0.0) || !(p.bpnn_learning_rate > 0.0))
    throw std::invalid_argument("estimation study: rbf_width, rbf_eta and bpnn_learning_rate must be > 0");

  using Rbf = control::RbfNetwork<2, kNodes, 1>;
  Rbf::Centres centres;
  for (int j = 0; j < kNodes; ++j) centres.col(j).setConstant(-1.5 + 0.5 * j);
  // The bound only guards against divergence here; it is far above the weights this study needs.
  Rbf rbf(centres, p.rbf_width, p.rbf_eta, 1e3);
  Bpnn<2, kNodes, 1> bpnn(p.bpnn_learning_rate);

  const auto steps = static_cast<std::size_t>(std::llround(p.duration_s / p.dt_s));
  EstimationStudyResult r;
  r.t_s.reserve(steps);
  r.truth.reserve(steps);
  r.rbf_estimate.reserve(steps);
  r.bpnn_estimate.reserve(steps);
  std::vector<double> rbf_err, bpnn_err;

  double y_prev = study_signal(signal, 0.0), y_prev2 = study_signal(signal, -p.dt_s);
  for (std::size_t k = 1; k <= steps; ++k) {
    const double t = static_cast<double>(k) * p.dt_s;
    const Eigen::Vector2d x(y_prev, (y_prev - y_prev2) / p.dt_s / kRateScale_radps);
    const double y = study_signal(signal, t);

    const Rbf::Hidden h = rbf.activations(x);
    const double y_rbf = rbf.output(h)(0);
    rbf.adapt(h, Eigen::Matrix<double, 1, 1>(y - y_rbf), p.dt_s);  // error-driven law W_dot = eta h e
    const double y_bp = bpnn.train(x, Eigen::Matrix<double, 1, 1>(y))(0);

    r.t_s.push_back(t);
    r.truth.push_back(y);
    r.rbf_estimate.push_back(y_rbf);
    r.bpnn_estimate.push_back(y_bp);
    if (t > p.warmup_s) {
      rbf_err.push_back(y - y_rbf);
      bpnn_err.push_back(y - y_bp);
    }
    y_prev2 = y_prev;
    y_prev = y;
  }
  r.rbf_band = quantile_of_abs(std::move(rbf_err), p.band_quantile);
  r.bpnn_band = quantile_of_abs(std::move(bpnn_err), p.band_quantile);
  return r;
}

}  // namespace cdcr::study
