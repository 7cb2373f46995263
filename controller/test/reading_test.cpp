// design/controllers.md asks for this reproduction: how to read eqs. 12-13. On a 3-axis double
// integrator in cm (a_ddot = u + d, d a lumped disturbance), with the paper's gains and a 0.5 cm start
// error, the FNITSMC law is run with lambda as PRINTED (sig(x)^gamma near zero,
// eps^(gamma - rho) sig(x)^gamma away from it) and with OUR reading (eps^(gamma - rho) sig(x)^rho near
// zero, sig(x)^gamma away), at the paper's 0.05 s sampling and at 1 ms. The control is held constant
// over each sample; the plant is integrated exactly over 0.1 ms sub-steps.

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>

#include "controller/algorithms.hpp"
#include "controller/sliding_math.hpp"

namespace cdcr::control {
namespace {

/// lambda of eqs. 12-13 exactly as printed; kept local to this test.
double printed_lambda(double x, double gamma, double rho, double eps) {
  if (std::abs(x) <= eps) return sig(x, gamma);
  return std::pow(eps, gamma - rho) * sig(x, gamma);
}

using Lambda = double (*)(double, double, double, double);

/// The FNITSMC law with a pluggable lambda (same structure as FnitsmcLaw: forward-Euler integral).
struct LocalLaw {
  FnitsmcParams p;
  Lambda lambda;
  Vec3 z = Vec3::Zero(), pending = Vec3::Zero();

  Vec3 command(const Vec3& e, const Vec3& ed, const Vec3& a_d_ddot, double dt) {
    z += dt * pending;
    Vec3 u;
    for (int i = 0; i < 3; ++i) {
      const double terms = p.phi1 * lambda(e(i), p.gamma1(), p.rho1, p.eps1_cm) +
                           p.phi2 * lambda(ed(i), p.gamma2, p.rho2, p.eps2_cmps);
      const double s = ed(i) + z(i);
      u(i) = a_d_ddot(i) + terms + p.k_m * s + p.k_n * sigmoid(s, p.sigmoid_delta_cmps);
      pending(i) = terms;
    }
    return u;
  }
};

struct Reference {
  Vec3 p, v, a;
};
Reference circle_cm(double t) {
  const double w = std::numbers::pi / 50.0;
  return {Vec3(20 * std::cos(w * t), 20 * std::sin(w * t), 10),
          Vec3(-20 * w * std::sin(w * t), 20 * w * std::cos(w * t), 0),
          Vec3(-20 * w * w * std::cos(w * t), -20 * w * w * std::sin(w * t), 0)};
}
Vec3 disturbance_cmps2(double t) { return Vec3(5 + 5 * std::sin(2 * t), -3 + 4 * std::cos(1.5 * t), 4 * std::sin(t)); }

struct Outcome {
  double mean_error_cm = std::numeric_limits<double>::infinity();
  double max_error_cm = std::numeric_limits<double>::infinity();
  double control_tv = std::numeric_limits<double>::infinity();  ///< sum_k ||u_k - u_(k-1)||_1, cm/s^2
  bool diverged = true;
};

template <typename Law>
Outcome simulate(Law&& law, double period_s) {
  constexpr double kDuration_s = 5.0, kSub_s = 1e-4;
  Vec3 a = circle_cm(0).p + Vec3(0.5, 0, 0), a_dot = Vec3::Zero();
  const int steps = static_cast<int>(std::lround(kDuration_s / period_s));
  const int sub = std::max(1, static_cast<int>(std::lround(period_s / kSub_s)));
  const double h = period_s / sub;
  double sum = 0, max_err = 0, tv = 0;
  Vec3 u_prev = Vec3::Zero();
  for (int k = 0; k < steps; ++k) {
    const double t = k * period_s;
    const Reference r = circle_cm(t);
    const Vec3 e = r.p - a, ed = r.v - a_dot;
    if (k == 0) law.reset(ed);
    const Vec3 u = law.command(e, ed, r.a, period_s);
    const double err = e.norm();
    if (!std::isfinite(err) || err > 1e3 || !u.allFinite()) return Outcome{};  // diverged
    sum += err;
    max_err = std::max(max_err, err);
    if (k > 0) tv += (u - u_prev).lpNorm<1>();
    u_prev = u;
    for (int j = 0; j < sub; ++j) {
      const Vec3 acc = u + disturbance_cmps2(t + (j + 0.5) * h);
      a += h * a_dot + 0.5 * h * h * acc;
      a_dot += h * acc;
    }
  }
  return {sum / steps, max_err, tv, false};
}

struct LocalAdapter {
  LocalLaw law;
  void reset(const Vec3& ed) {
    law.z = -ed;
    law.pending.setZero();
  }
  Vec3 command(const Vec3& e, const Vec3& ed, const Vec3& a, double dt) { return law.command(e, ed, a, dt); }
};

struct LibraryAdapter {
  FnitsmcLaw law{FnitsmcParams{}};
  void reset(const Vec3& ed) { law.reset(ed); }
  Vec3 command(const Vec3& e, const Vec3& ed, const Vec3& a, double dt) {
    law.advance(dt);
    Vec3 s;
    return law.evaluate(e, ed, a, s);
  }
};

TEST(PaperReading, LocalReplicaMatchesLibraryLaw) {
  // The comparison below is only fair if the replica is the library law with another lambda.
  LocalAdapter local{LocalLaw{FnitsmcParams{}, &fnitsmc_lambda}};
  LibraryAdapter lib;
  const Outcome a = simulate(local, 1e-3), b = simulate(lib, 1e-3);
  ASSERT_FALSE(b.diverged);
  EXPECT_NEAR(a.mean_error_cm, b.mean_error_cm, 1e-12);
  EXPECT_NEAR(a.control_tv, b.control_tv, 1e-9 * b.control_tv);
}

TEST(PaperReading, OursBeatsThePrintedEquations) {
  for (double period_s : {0.05, 1e-3}) {
    LocalAdapter printed{LocalLaw{FnitsmcParams{}, &printed_lambda}};
    LibraryAdapter ours;
    const Outcome p = simulate(printed, period_s), o = simulate(ours, period_s);
    std::printf("[eqs. 12-13 at %.3f s] printed: %s mean %.4g cm, control TV %.4g cm/s^2 | ours: mean %.4f cm, "
                "max %.4f cm, control TV %.4g cm/s^2\n",
                period_s, p.diverged ? "DIVERGED" : "", p.mean_error_cm, p.control_tv, o.mean_error_cm,
                o.max_error_cm, o.control_tv);
    ASSERT_FALSE(o.diverged);
    EXPECT_LT(o.mean_error_cm, 0.2);
    EXPECT_LE(o.max_error_cm, 0.5 + 1e-9);  // bounded: never beyond the start error
    EXPECT_LT(o.mean_error_cm, p.mean_error_cm);
    EXPECT_LT(o.control_tv, p.control_tv);
  }
}

}  // namespace
}  // namespace cdcr::control
