// The closed-form cycle dynamics (controller/nominal_dynamics.hpp) against the model's own numeric
// path (NominalModel::task_dynamics: central differences of M(q) and of J(q)), over many random
// configurations, plus the analytic derivatives against finite differences of the model's M and J.
//
// Tolerances: the numeric path has a central-difference error of order step^2 |d^3 M| (truncation,
// ~1e-12 here) and eps |M| / step (round-off, ~1e-9 relative at step 1e-6), so the two must agree to
// about 1e-8 relative; 1e-7 is asserted (with an absolute floor for terms that vanish, e.g. K_hat at
// q_dot = 0), and the worst observed error is printed so a drift shows before it fails.
// Exception: near the model's own series switch (bending angle 1e-3 rad) its closed forms keep only
// ~eps / t^2 = 2e-10 relative, which its 1e-6 difference steps amplify: there its K_hat is off by up
// to ~1e-6 relative, and 2e-6 is allowed. At two such states a 40-digit mpmath evaluation of the same
// equations (controller/test/task_dynamics_reference.py) agrees with the closed form here to 1e-15
// and with the model's numeric path only to 2e-6: the error is the reference's.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "controller/nominal_dynamics.hpp"
#include "model/nominal_model.hpp"

namespace cdcr::control {
namespace {

constexpr double kRelTol = 1e-7;
constexpr double kNearSwitchTol = 2e-6;

/// Random states over the whole chart (bending angle up to 3 rad, any plane, lengths from 0.15 to
/// 0.35 m, rates up to 2 rad/s and 0.2 m/s), plus the special angles: straight, tiny, at the model's
/// 1e-3 series switch, and at this file's 0.5 rad series switch of every mass point (k theta / 6 = 0.5).
struct State {
  Vec3 q, q_dot;
};
std::vector<State> states(int random_count) {
  std::mt19937 rng(20261214);
  std::uniform_real_distribution<double> angle(0.0, 3.0), plane(-std::numbers::pi, std::numbers::pi), length(0.15, 0.35),
      rate(-2.0, 2.0), length_rate(-0.2, 0.2);
  std::vector<double> thetas;
  for (int i = 0; i < random_count; ++i) thetas.push_back(angle(rng));
  for (double t : {0.0, 1e-9, 1e-6, 1e-3 - 1e-12, 1e-3 + 1e-12, 0.1}) thetas.push_back(t);
  for (int k = 1; k <= 6; ++k)
    for (double d : {-1e-9, 0.0, 1e-9}) thetas.push_back(0.5 * 6.0 / k + d);
  std::vector<State> out;
  for (double theta : thetas) {
    const double phi = plane(rng);
    State s;
    s.q << theta * std::cos(phi), theta * std::sin(phi), length(rng);
    s.q_dot << rate(rng), rate(rng), length_rate(rng);
    out.push_back(s);
    if (out.size() % 7 == 0) {  // some at rest: K_hat must vanish in both
      s.q_dot.setZero();
      out.push_back(s);
    }
  }
  return out;
}

/// The tolerance at q: looser within a decade of the model's 1e-3 rad series switch.
double tolerance(const Vec3& q) {
  const double theta = std::hypot(q.x(), q.y());
  return theta > 1e-4 && theta < 1e-2 ? kNearSwitchTol : kRelTol;
}

/// ||a - b|| / (||b|| + floor): the relative error, with an absolute floor for terms that vanish.
template <class A, class B>
double error(const A& a, const B& b, double floor) {
  return (a - b).norm() / (b.norm() + floor);
}

struct Worst {
  const char* what;
  double value = 0.0;
  void add(double e) { value = std::max(value, e); }
  ~Worst() { std::printf("  worst %-30s %.3e\n", what, value); }
};

TEST(NominalDynamics, TaskDynamicsMatchesModelNumericPath) {
  const model::NominalModel model{model::NominalParams{}};
  const NominalDynamics fast(model);
  Worst i_hat{"I_hat"}, k_hat{"K_hat a_dot"}, g_hat{"G_hat"};
  for (const State& s : states(3000)) {
    const model::TaskDynamics ref = model.task_dynamics(s.q, s.q_dot);
    const model::TaskDynamics got = fast.task_dynamics(s.q, s.q_dot);
    // K_hat's floor: the size of its damping part, so a vanishing Coriolis term is compared absolutely.
    const double k_floor = 1e-3 * (1.0 + s.q_dot.norm());
    const double ei = error(got.I_hat, ref.I_hat, 0.0), ek = error(got.K_hat_a_dot_N, ref.K_hat_a_dot_N, k_floor),
                 eg = error(got.G_hat_N, ref.G_hat_N, 1e-3);
    i_hat.add(ei);
    k_hat.add(ek);
    g_hat.add(eg);
    ASSERT_LT(ei, tolerance(s.q)) << "q = " << s.q.transpose() << ", q_dot = " << s.q_dot.transpose();
    ASSERT_LT(ek, tolerance(s.q)) << "q = " << s.q.transpose() << ", q_dot = " << s.q_dot.transpose() << "\n got "
                           << got.K_hat_a_dot_N.transpose() << "\n ref " << ref.K_hat_a_dot_N.transpose();
    ASSERT_LT(eg, tolerance(s.q)) << "q = " << s.q.transpose();
    if (s.q_dot.isZero(0.0)) {
      EXPECT_LT(got.K_hat_a_dot_N.norm(), 1e-12);
    }
  }
}

TEST(NominalDynamics, CycleMatchesModelJacobianAndTaskDynamics) {
  const model::NominalModel model{model::NominalParams{}};
  const NominalDynamics fast(model);
  Worst jac{"tip Jacobian (cycle)"}, q_dot{"q_dot (cycle)"};
  for (const State& s : states(500)) {
    const Mat3 ref_jac = model.tip_jacobian(s.q);
    const Vec3 v_WT = ref_jac * s.q_dot;
    NominalCycle cycle;
    ASSERT_TRUE(fast.evaluate(s.q, v_WT, cycle)) << s.q.transpose();
    jac.add(error(cycle.tip_jacobian, ref_jac, 0.0));
    q_dot.add(error(cycle.q_dot, s.q_dot, 1e-6));
    EXPECT_LT(error(cycle.tip_jacobian, ref_jac, 0.0), tolerance(s.q) == kRelTol ? 1e-12 : 1e-10) << "q = " << s.q.transpose();
    EXPECT_LT(error(cycle.q_dot, s.q_dot, 1e-6), 1e-9);
    const model::TaskDynamics ref = model.task_dynamics(s.q, cycle.q_dot);
    EXPECT_LT(error(cycle.dyn.I_hat, ref.I_hat, 0.0), tolerance(s.q));
    EXPECT_LT(error(cycle.dyn.K_hat_a_dot_N, ref.K_hat_a_dot_N, 1e-3 * (1.0 + s.q_dot.norm())), tolerance(s.q)) << "q = " << s.q.transpose() << " q_dot = " << s.q_dot.transpose();
    EXPECT_LT(error(cycle.dyn.G_hat_N, ref.G_hat_N, 1e-3), tolerance(s.q));
  }
}

// The Christoffel form from central differences of the model's M(q): the numeric dM/dq the model's
// task_dynamics() used, written independently of it.
Vec3 numeric_coriolis(const model::NominalModel& model, const Vec3& q, const Vec3& q_dot, double step) {
  Mat3 dmass[3];
  for (int k = 0; k < 3; ++k) {
    Vec3 dq = Vec3::Zero();
    dq(k) = step;
    dmass[k] = (model.mass_matrix(q + dq) - model.mass_matrix(q - dq)) / (2.0 * step);
  }
  Vec3 c = Vec3::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c(i) += (dmass[k](i, j) - 0.5 * dmass[i](j, k)) * q_dot(j) * q_dot(k);
  return c;
}

TEST(NominalDynamics, AnalyticVsNumericDerivatives) {
  const model::NominalModel model{model::NominalParams{}};
  const NominalDynamics fast(model);
  Worst mass{"M(q)"}, coriolis{"C(q, q_dot) q_dot"}, bias{"J_dot q_dot"};
  for (const State& s : states(1000)) {
    const Mat3 m_ref = model.mass_matrix(s.q);
    const double e_mass = error(fast.mass_matrix(s.q), m_ref, 0.0);
    mass.add(e_mass);
    EXPECT_LT(e_mass, 1e-12) << s.q.transpose();
    const double far = tolerance(s.q) == kRelTol ? 1.0 : 100.0;  // the model's own J loses digits near 1e-3 rad
    EXPECT_LT(error(fast.tip_jacobian(s.q), model.tip_jacobian(s.q), 0.0), far * 1e-12) << s.q.transpose();
    EXPECT_LT(error(fast.potential_force(s.q), model.potential_force(s.q), 1e-3), far * 1e-12) << s.q.transpose();

    // Scale of the Coriolis force: |dM/dq| |q_dot|^2 with |dM/dq| ~ |M_moving| / L; floor it there.
    const double c_floor = 0.11 * s.q_dot.squaredNorm() / s.q.z() + 1e-12;
    const double e_c = error(fast.coriolis_force(s.q, s.q_dot), numeric_coriolis(model, s.q, s.q_dot, 1e-5), c_floor);
    coriolis.add(e_c);
    EXPECT_LT(e_c, 100 * tolerance(s.q)) << s.q.transpose() << " / " << s.q_dot.transpose();

    // J_dot q_dot by a central difference of the model's tip Jacobian along q_dot (unit step, then scaled).
    const double n = s.q_dot.norm();
    if (n == 0.0) {
      EXPECT_TRUE(fast.tip_jacobian_rate_times(s.q, s.q_dot).isZero(0.0));
      continue;
    }
    const double h = 1e-5;
    const Vec3 dir = s.q_dot / n;
    const Vec3 ref = (model.tip_jacobian(s.q + h * dir) - model.tip_jacobian(s.q - h * dir)) / (2.0 * h) * s.q_dot * n;
    const double e_b = error(fast.tip_jacobian_rate_times(s.q, s.q_dot), ref, 1e-3 * n * n);
    bias.add(e_b);
    EXPECT_LT(e_b, 100 * tolerance(s.q)) << s.q.transpose() << " / " << s.q_dot.transpose();
  }
}

TEST(NominalDynamics, OtherMassPointCountsAndParameters) {
  for (int points : {1, 2, 5, 13, 64}) {
    model::NominalParams p;
    p.mass_points = points;
    p.motor_inertia_kg_m2 = 2e-4;  // the disks' share of M larger: the Coriolis part matters more
    p.net_weight_N = -0.3;         // buoyant
    const model::NominalModel model{p};
    const NominalDynamics fast(model);
    for (const State& s : states(100)) {
      const model::TaskDynamics ref = model.task_dynamics(s.q, s.q_dot);
      const model::TaskDynamics got = fast.task_dynamics(s.q, s.q_dot);
      EXPECT_LT(error(got.I_hat, ref.I_hat, 0.0), tolerance(s.q)) << points;
      EXPECT_LT(error(got.K_hat_a_dot_N, ref.K_hat_a_dot_N, 1e-3 * (1.0 + s.q_dot.norm())), tolerance(s.q)) << points;
      EXPECT_LT(error(got.G_hat_N, ref.G_hat_N, 1e-3), tolerance(s.q)) << points;
    }
  }
}

TEST(NominalDynamics, SingularJacobianIsRejected) {
  const model::NominalModel model{model::NominalParams{}};
  const NominalDynamics fast(model);
  NominalCycle cycle;
  // Zero length: the bending columns of J vanish.
  EXPECT_FALSE(fast.evaluate(Vec3(0.3, 0.1, 0.0), Vec3(0.0, 0.01, 0.0), cycle));
  EXPECT_TRUE(fast.evaluate(Vec3(0.3, 0.1, 0.25), Vec3(0.0, 0.01, 0.0), cycle));
}

}  // namespace
}  // namespace cdcr::control
