#include "tools/sim/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cdcr::study {

TrackingMetrics compute_metrics(std::span<const double> t_s, std::span<const double> error_cm,
                                std::span<const Vec4> tensions_N, double convergence_band_cm) {
  TrackingMetrics m;
  const std::size_t n = error_cm.size();
  if (n == 0) return m;
  double sum = 0, sum_sq = 0;
  for (double e : error_cm) {
    sum += e;
    sum_sq += e * e;
    m.peak_error_cm = std::max(m.peak_error_cm, e);
  }
  m.mean_abs_error_cm = sum / static_cast<double>(n);
  m.rms_error_cm = std::sqrt(sum_sq / static_cast<double>(n));
  double var = 0;
  for (double e : error_cm) var += (e - m.mean_abs_error_cm) * (e - m.mean_abs_error_cm);
  m.variance_cm2 = var / static_cast<double>(n);

  // Scan backwards for the last sample outside the band.
  m.convergence_time_s = t_s.front();
  for (std::size_t k = n; k-- > 0;) {
    if (error_cm[k] > convergence_band_cm) {
      m.convergence_time_s = k + 1 < n ? t_s[k + 1] : std::numeric_limits<double>::quiet_NaN();
      break;
    }
  }
  m.start_error_cm = error_cm.front();
  m.band_reached_s = m.converged_mean_error_cm = m.converged_peak_error_cm = std::numeric_limits<double>::quiet_NaN();
  const auto reached = std::find_if(error_cm.begin(), error_cm.end(), [&](double e) { return e <= convergence_band_cm; });
  if (reached != error_cm.end()) {
    const std::size_t first = static_cast<std::size_t>(reached - error_cm.begin());
    m.band_reached_s = t_s[first];
    double converged_sum = 0, converged_peak = 0;
    std::size_t converged_n = 0;
    for (std::size_t k = first; k < n; ++k) {
      converged_sum += error_cm[k];
      converged_peak = std::max(converged_peak, error_cm[k]);
      ++converged_n;
    }
    m.converged_mean_error_cm = converged_sum / static_cast<double>(converged_n);
    m.converged_peak_error_cm = converged_peak;
  }
  for (std::size_t k = 1; k < tensions_N.size(); ++k) m.control_tv_N += (tensions_N[k] - tensions_N[k - 1]).lpNorm<1>();
  return m;
}

}  // namespace cdcr::study
