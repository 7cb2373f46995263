#pragma once
/// @file
/// Scalar building blocks of the sliding-mode laws, applied element-wise by the controllers.
/// All real-time safe.

#include <cmath>

namespace cdcr::control {

/// sig(x)^k = |x|^k sgn(x) (eq. 14), k > 0; sig(0)^k = 0.
inline double sig(double x, double k) noexcept { return std::copysign(std::pow(std::abs(x), k), x); }

/// sgn with sgn(0) = 0.
inline double sgn(double x) noexcept { return static_cast<double>((x > 0.0) - (x < 0.0)); }

/// lambda(x) of eqs. 12-13 as design/controllers.md reads them: the smooth power rho >= 1 near zero
/// (finite slope, no singularity), the fractional power gamma in (0, 1) away from zero; the two
/// branches meet at |x| = eps with the value eps^gamma.
inline double fnitsmc_lambda(double x, double gamma, double rho, double eps) noexcept {
  if (std::abs(x) <= eps) return std::pow(eps, gamma - rho) * sig(x, rho);
  return sig(x, gamma);
}

/// The smooth replacement of sgn in the reaching law (eq. 15): s / (|s| + delta), delta > 0.
inline double sigmoid(double s, double delta) noexcept { return s / (std::abs(s) + delta); }

/// Inverse of the strictly increasing, odd reaching term g(s) = k_m s + k_n s / (|s| + delta)
/// (k_m > 0, k_n >= 0, delta > 0): returns the s with g(s) = r. For s >= 0, g(s) = r is the quadratic
/// k_m s^2 + (k_m delta + k_n - r) s - r delta = 0 whose non-negative root is taken in the form that
/// does not cancel; s < 0 follows by symmetry.
inline double invert_reaching_term(double r, double k_m, double k_n, double delta) noexcept {
  const double a = std::abs(r);
  const double b = k_m * delta + k_n - a;
  const double root = std::sqrt(b * b + 4.0 * k_m * a * delta);
  const double s = b > 0.0 ? 2.0 * a * delta / (b + root) : (root - b) / (2.0 * k_m);
  return std::copysign(s, r);
}

}  // namespace cdcr::control
