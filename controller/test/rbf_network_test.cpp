// The RBF network of ANN-FNITSMC: its activations and its adaptive law with the projection.

#include <cmath>

#include <gtest/gtest.h>

#include "controller/rbf_network.hpp"

namespace cdcr::control {
namespace {

TEST(RbfNetwork, ActivationsAreGaussiansOfTheDistanceToEachCentre) {
  RbfNetwork<2, 3, 1>::Centres c;
  c << 0.0, 1.0, -2.0,  //
      0.0, 1.0, 0.5;
  RbfNetwork<2, 3, 1> net(c, 0.7, 1.0, 10.0);
  const Eigen::Vector2d x(0.3, -0.4);
  const auto h = net.activations(x);
  for (int j = 0; j < 3; ++j) {
    const double d2 = (x - c.col(j)).squaredNorm();
    EXPECT_NEAR(h(j), std::exp(-d2 / (2 * 0.49)), 1e-15);
  }
}

TEST(RbfNetwork, AdaptiveLawFollowsEulerStepAndProjectionBoundsTheNorm) {
  RbfNetwork<2, 3, 2>::Centres c = RbfNetwork<2, 3, 2>::Centres::Zero();
  RbfNetwork<2, 3, 2> net(c, 1.0, 2.0, 1.0);
  const RbfNetwork<2, 3, 2>::Hidden h(0.5, 0.25, 1.0);
  const Eigen::Vector2d drive(0.1, -0.2);
  net.adapt(h, drive, 0.01);
  const Eigen::Matrix<double, 3, 2> expected = 2.0 * 0.01 * h * drive.transpose();
  EXPECT_LT((net.weights() - expected).norm(), 1e-15);
  for (int k = 0; k < 10000; ++k) net.adapt(h, drive, 0.01);
  EXPECT_NEAR(net.weights().norm(), 1.0, 1e-12);  // projected onto the bound, direction kept
  EXPECT_LT((net.weights().normalized() - expected.normalized()).norm(), 1e-12);
}

}  // namespace
}  // namespace cdcr::control
