#pragma once
/// @file
/// Gaussian radial-basis-function network with a linear output layer and the error-driven adaptive
/// law of the paper (eq. 23), kept inside a Frobenius-norm ball by projection.

#include <cmath>

#include <Eigen/Core>

namespace cdcr::control {

/// Fixed-size RBF network y = W^T h(x), h_j(x) = exp(-||x - c_j||^2 / (2 width^2)) (eq. 18).
/// Every method except the constructor is real-time safe.
template <int Inputs, int Nodes, int Outputs>
class RbfNetwork {
 public:
  using Input = Eigen::Matrix<double, Inputs, 1>;
  using Hidden = Eigen::Matrix<double, Nodes, 1>;
  using Output = Eigen::Matrix<double, Outputs, 1>;
  using Centres = Eigen::Matrix<double, Inputs, Nodes>;  ///< column j is c_j
  using Weights = Eigen::Matrix<double, Nodes, Outputs>;

  RbfNetwork() = default;
  /// width > 0, eta >= 0, w_max > 0 (the caller validates). Weights start at zero.
  RbfNetwork(const Centres& centres, double width, double eta, double w_max) noexcept
      : centres_(centres), inv_two_width_sq_(1.0 / (2.0 * width * width)), eta_(eta), w_max_(w_max) {}

  Hidden activations(const Input& x) const noexcept {
    Hidden h;
    for (int j = 0; j < Nodes; ++j) h(j) = std::exp(-(x - centres_.col(j)).squaredNorm() * inv_two_width_sq_);
    return h;
  }

  Output output(const Hidden& h) const noexcept { return weights_.transpose() * h; }

  /// One forward-Euler step of W_dot = eta h drive^T, then projection onto ||W||_F <= w_max. Projection
  /// onto a convex set containing the ideal weights never increases the distance to them, so the
  /// Lyapunov argument of the paper survives while the weights stay bounded (Assumption 2).
  void adapt(const Hidden& h, const Output& drive, double dt_s) noexcept {
    weights_.noalias() += (eta_ * dt_s) * h * drive.transpose();
    project();
  }

  const Weights& weights() const noexcept { return weights_; }
  /// Sets the weights, projected onto the bound.
  void set_weights(const Weights& w) noexcept {
    weights_ = w;
    project();
  }
  double weight_bound() const noexcept { return w_max_; }
  double eta() const noexcept { return eta_; }

 private:
  void project() noexcept {
    const double norm = weights_.norm();
    if (norm > w_max_) weights_ *= w_max_ / norm;
  }

  Centres centres_ = Centres::Zero();
  double inv_two_width_sq_ = 0.5;
  double eta_ = 0.0;
  double w_max_ = 1.0;
  Weights weights_ = Weights::Zero();
};

}  // namespace cdcr::control
