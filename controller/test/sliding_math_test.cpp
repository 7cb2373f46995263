// lambda continuity and monotonicity, sig() properties, the closed-form inverse of the reaching term.

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "controller/controller_params.hpp"
#include "controller/sliding_math.hpp"

namespace cdcr::control {
namespace {

TEST(SlidingMath, SigIsOddMonotoneAndMatchesPower) {
  for (double k : {1.0 / 9.0, 0.2, 1.0, 5.0 / 3.0, 5.0}) {
    EXPECT_EQ(sig(0.0, k), 0.0);
    double prev = -1e300;
    for (double x = -3.0; x <= 3.0; x += 0.01) {
      EXPECT_DOUBLE_EQ(sig(-x, k), -sig(x, k));
      EXPECT_NEAR(std::abs(sig(x, k)), std::pow(std::abs(x), k), 1e-15);
      EXPECT_GE(sig(x, k), prev);
      prev = sig(x, k);
    }
  }
}

TEST(SlidingMath, LambdaIsContinuousAtEpsAndMonotone) {
  const FnitsmcParams p;
  const double gammas[] = {p.gamma1(), p.gamma2};
  for (double gamma : gammas) {
    for (double eps : {0.1, 0.5, 2.0}) {
      for (double sign : {-1.0, 1.0}) {
        const double inside = fnitsmc_lambda(sign * eps, gamma, p.rho1, eps);
        const double outside = fnitsmc_lambda(sign * std::nextafter(eps, 10.0), gamma, p.rho1, eps);
        EXPECT_NEAR(inside, sign * std::pow(eps, gamma), 1e-12);
        EXPECT_NEAR(outside, inside, 1e-12);
      }
      double prev = -1e300;
      for (double x = -3 * eps; x <= 3 * eps; x += eps / 997.0) {
        const double v = fnitsmc_lambda(x, gamma, p.rho1, eps);
        EXPECT_GE(v, prev) << "x = " << x;
        prev = v;
      }
      // Nonsingular: the slope near zero is finite (rho >= 1), unlike sig(x)^gamma's.
      const double h = 1e-9;
      EXPECT_LT(fnitsmc_lambda(h, gamma, p.rho1, eps) / h, 1.0);
    }
  }
}

// The hoisted form the control cycle uses against the reference definition, for integral rho (the
// multiplication path, paper's 5) and non-integral rho (the pow path), on both branches and at eps.
TEST(SlidingMath, HoistedLambdaEqualsReference) {
  for (double rho : {1.0, 2.0, 5.0, 7.5}) {
    for (double gamma : {1.0 / 9.0, 0.2, 0.7}) {
      for (double eps : {0.05, 0.1, 1.0}) {
        const FnitsmcLambda lambda(gamma, rho, eps);
        double worst = 0.0;
        for (double x = -3.0; x <= 3.0; x += 0.0037) {
          for (double y : {x, eps, -eps, std::nextafter(eps, 0.0), std::nextafter(eps, 1.0), 0.0, 1e-300}) {
            const double ref = fnitsmc_lambda(y, gamma, rho, eps);
            worst = std::max(worst, std::abs(lambda(y) - ref) / (std::abs(ref) + 1e-300));
            ASSERT_EQ(std::signbit(lambda(y)), std::signbit(ref)) << y;
          }
        }
        // Repeated squaring rounds at most ~2 log2(rho) times: a few ulp.
        EXPECT_LT(worst, 1e-14) << "gamma " << gamma << " rho " << rho << " eps " << eps;
      }
    }
  }
  EXPECT_EQ(FnitsmcLambda(0.2, 5.0, 0.1)(0.0), 0.0);
}

TEST(SlidingMath, ReachingTermInverseSolvesTheEquation) {
  const double k_m = 20, k_n = 5;
  for (double delta : {0.01, 0.5, 3.0}) {
    for (double r = -500.0; r <= 500.0; r += 0.37) {
      const double s = invert_reaching_term(r, k_m, k_n, delta);
      EXPECT_NEAR(k_m * s + k_n * sigmoid(s, delta), r, 1e-12 * std::max(1.0, std::abs(r)));
    }
    EXPECT_EQ(invert_reaching_term(0.0, k_m, k_n, delta), 0.0);
  }
  // k_n = 0: the term is linear.
  EXPECT_NEAR(invert_reaching_term(7.0, 2.0, 0.0, 0.5), 3.5, 1e-15);
}

}  // namespace
}  // namespace cdcr::control
