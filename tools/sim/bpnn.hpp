#pragma once
/// @file
/// Back-propagation network (one hidden sigmoid layer, linear output, plain gradient descent): the
/// comparison estimator of the paper's section 4.1. Not used in control.

#include <cmath>
#include <cstdint>

#include <Eigen/Core>

namespace cdcr::study {

/// Fixed-size two-layer perceptron y = W2 sigma(W1 x + b1) + b2, trained online by one gradient step on
/// 1/2 ||y_target - y||^2 per sample. Real-time safe after construction.
template <int Inputs, int HiddenNodes, int Outputs>
class Bpnn {
 public:
  using Input = Eigen::Matrix<double, Inputs, 1>;
  using Hidden = Eigen::Matrix<double, HiddenNodes, 1>;
  using Output = Eigen::Matrix<double, Outputs, 1>;

  /// Weights start uniform in [-init_scale, init_scale] from a fixed-seed generator (reproducible).
  explicit Bpnn(double learning_rate, double init_scale = 0.5, std::uint64_t seed = 1) noexcept
      : learning_rate_(learning_rate) {
    std::uint64_t state = seed;
    auto uniform = [&state, init_scale]() {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;  // Knuth's MMIX LCG
      return init_scale * (2.0 * static_cast<double>(state >> 11) / 9007199254740992.0 - 1.0);
    };
    for (int i = 0; i < w1_.size(); ++i) w1_.data()[i] = uniform();
    for (int i = 0; i < w2_.size(); ++i) w2_.data()[i] = uniform();
    b1_.setZero();
    b2_.setZero();
  }

  using W1 = Eigen::Matrix<double, HiddenNodes, Inputs>;
  using W2 = Eigen::Matrix<double, Outputs, HiddenNodes>;

  const W1& w1() const noexcept { return w1_; }
  const Hidden& b1() const noexcept { return b1_; }
  const W2& w2() const noexcept { return w2_; }
  const Output& b2() const noexcept { return b2_; }
  void set_parameters(const W1& w1, const Hidden& b1, const W2& w2, const Output& b2) noexcept {
    w1_ = w1;
    b1_ = b1;
    w2_ = w2;
    b2_ = b2;
  }

  Output predict(const Input& x) const noexcept {
    Hidden hidden;
    return forward(x, hidden);
  }

  /// Predicts y(x), then takes one gradient step towards target; returns the prediction made
  /// before the step (the online estimate).
  Output train(const Input& x, const Output& target) noexcept {
    Hidden hidden;
    const Output y = forward(x, hidden);
    const Output err = target - y;
    // Back-propagate before changing W2: d/dz1 = (W2^T err) .* sigma'(z1), sigma' = h (1 - h).
    const Hidden delta_hidden = (w2_.transpose() * err).cwiseProduct(hidden.cwiseProduct(Hidden::Ones() - hidden));
    w2_.noalias() += learning_rate_ * err * hidden.transpose();
    b2_ += learning_rate_ * err;
    w1_.noalias() += learning_rate_ * delta_hidden * x.transpose();
    b1_ += learning_rate_ * delta_hidden;
    return y;
  }

 private:
  Output forward(const Input& x, Hidden& hidden) const noexcept {
    const Hidden z = w1_ * x + b1_;
    for (int j = 0; j < HiddenNodes; ++j) hidden(j) = 1.0 / (1.0 + std::exp(-z(j)));
    return w2_ * hidden + b2_;
  }

  double learning_rate_;
  W1 w1_;
  Hidden b1_;
  W2 w2_;
  Output b2_;
};

}  // namespace cdcr::study
