// Anti-windup: while the tension allocation saturates, FNITSMC's integral and ANN-FNITSMC's weights do
// not push the command further past what the tensions can deliver (the shortfall, computed here from
// the model, does not grow); without saturation both move (the hold is the saturation's).

#include <cstdio>
#include <string>
#include <string_view>

#include <Eigen/LU>

#include <gtest/gtest.h>

#include "controller/algorithms.hpp"

namespace cdcr::control::test {
namespace {

const model::NominalModel& nominal() {
  static const model::NominalModel m{model::NominalParams{}};
  return m;
}

const Vec3 kBentReference_m(0.10, 0.0, 0.25);

/// A tip held still `offset_m` from a fixed reference: every cycle asks for the same large force.
ControlInput held_input(double t_s, const Vec3& reference_m, const Vec3& offset_m) {
  ControlInput in;
  in.t_s = t_s;
  in.reference.p_m = reference_m;
  in.p_WT_m = reference_m + offset_m;
  return in;
}

ControllersParams ceiling(double max_tension_N) {
  ControllersParams controllers;
  controllers.allocation.max_tension_N = max_tension_N;
  return controllers;
}

/// |force the output tensions deliver - T0 asked for|, computed here from the model (J^T F = -C^T T).
double shortfall_N(const ControlInput& in, const ControlOutput& out) {
  Vec3 q;
  EXPECT_TRUE(nominal().configuration_from_tip(in.p_WT_m, q));
  const Vec3 delivered = nominal().tip_jacobian(q).transpose().partialPivLu().solve(nominal().generalized_force(out.tension_N));
  return (delivered - out.task_force_N).norm();
}

struct Held {
  int saturated_cycles = 0;
  double early_shortfall_N = 0, late_shortfall_N = 0;  ///< after 10 and after all cycles
  double integral_change_cmps = 0;                     ///< |z(end) - z(after the first cycle)|
  double weight_change = 0;                            ///< ||W(end) - W(after the first cycle)||_F
};

Held run_held(std::string_view algorithm, const ControllersParams& controllers, const Vec3& reference_m, const Vec3& offset_m,
              int cycles) {
  auto c = make_controller(algorithm);
  c->configure(nominal(), controllers);
  const double dt = 1e-3;
  ControlOutput out;
  c->activate(held_input(0.0, reference_m, offset_m), nullptr);
  Held h;
  ControllerState first;
  for (int k = 0; k < cycles; ++k) {
    const ControlInput in = held_input(k * dt, reference_m, offset_m);
    if (c->update(in, dt, out) == UpdateStatus::kTensionSaturated) ++h.saturated_cycles;
    // The first cycle's integrand is applied by the second update: measure from the first on.
    if (k == 0) first = c->export_state();
    if (k == 9) h.early_shortfall_N = shortfall_N(in, out);
    h.late_shortfall_N = shortfall_N(in, out);
  }
  const ControllerState last = c->export_state();
  h.integral_change_cmps = (last.integral_cmps - first.integral_cmps).norm();
  h.weight_change = (last.weights - first.weights).norm();
  return h;
}

class AntiWindup : public ::testing::TestWithParam<std::string_view> {};

TEST_P(AntiWindup, TheCommandDoesNotRunAwayFromACeilingItCannotPass) {
  // A 4 N ceiling (2 N floor) cannot even hold the bent pose, let alone correct a 2 cm error.
  const Held h = run_held(GetParam(), ceiling(4.0), kBentReference_m, Vec3(0.0, 0.02, 0.0), 500);
  EXPECT_EQ(h.saturated_cycles, 500);
  // Without anti-windup the integral (and the weights) keep pushing T0 past the ceiling: the
  // shortfall grows by about a newton over these 0.5 s.
  EXPECT_LE(h.late_shortfall_N, h.early_shortfall_N + 1e-3) << "early " << h.early_shortfall_N;
  std::printf("%s at the ceiling: shortfall %.4f N after 10 cycles, %.4f N after 500\n", std::string(GetParam()).c_str(),
              h.early_shortfall_N, h.late_shortfall_N);
}

TEST_P(AntiWindup, TheCommandDoesNotRunAwayFromTheFloor) {
  // The straight tip at its rest length, the reference 3 cm beyond it: only cables that push would
  // get there, and they are at their floor.
  const Held h = run_held(GetParam(), ControllersParams{}, Vec3(0.0, 0.0, 0.33), Vec3(0.0, 0.0, -0.03), 500);
  EXPECT_EQ(h.saturated_cycles, 500);
  EXPECT_LE(h.late_shortfall_N, h.early_shortfall_N + 1e-3) << "early " << h.early_shortfall_N;
  std::printf("%s at the floor: shortfall %.4f N after 10 cycles, %.4f N after 500\n", std::string(GetParam()).c_str(),
              h.early_shortfall_N, h.late_shortfall_N);
}

TEST_P(AntiWindup, IntegralAndWeightsMoveWhenTheAllocationDoesNotSaturate) {
  const Held h = run_held(GetParam(), ControllersParams{}, kBentReference_m, Vec3(0.0, 0.02, 0.0), 500);
  EXPECT_EQ(h.saturated_cycles, 0);
  EXPECT_GT(h.integral_change_cmps, 0.1);  // the same 500 ms integrate phi1 lambda1(2 cm) and more
  if (GetParam() == "ann-fnitsmc") EXPECT_GT(h.weight_change, 1e-4);
}

INSTANTIATE_TEST_SUITE_P(SlidingModes, AntiWindup, ::testing::Values("fnitsmc", "ann-fnitsmc"),
                         [](const auto& info) { return info.param == "fnitsmc" ? "Fnitsmc" : "AnnFnitsmc"; });

}  // namespace
}  // namespace cdcr::control::test
