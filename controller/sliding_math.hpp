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

/// fnitsmc_lambda with its constants hoisted out of the control cycle: eps^(gamma - rho) is computed
/// once, and an integral rho (the paper's 5) is raised by multiplication, so a call costs at most one
/// pow (the fractional branch) instead of three. Equal to fnitsmc_lambda to a few ulp.
class FnitsmcLambda {
 public:
  FnitsmcLambda() = default;
  /// gamma in (0, 1), rho >= 1, eps > 0 (the caller validates).
  FnitsmcLambda(double gamma, double rho, double eps) noexcept
      : gamma_(gamma), rho_(rho), eps_(eps), inner_scale_(std::pow(eps, gamma - rho)),
        integer_rho_(rho == std::floor(rho) && rho >= 1.0 && rho <= 32.0 ? static_cast<int>(rho) : 0) {}

  double operator()(double x) const noexcept {
    const double a = std::abs(x);
    if (a > eps_) return std::copysign(std::pow(a, gamma_), x);
    return std::copysign(inner_scale_ * (integer_rho_ > 0 ? integer_power(a, integer_rho_) : std::pow(a, rho_)), x);
  }

 private:
  static double integer_power(double a, int k) noexcept {
    double result = 1.0;
    for (; k > 0; k >>= 1, a *= a)
      if (k & 1) result *= a;
    return result;
  }

  double gamma_ = 0.2, rho_ = 5.0, eps_ = 0.1;
  double inner_scale_ = 1.0;
  int integer_rho_ = 5;  ///< rho when it is an integer in [1, 32], else 0 (use pow)
};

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
