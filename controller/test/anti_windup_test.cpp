// Anti-windup: while the tension allocation saturates, FNITSMC's integral and ANN-FNITSMC's weights
// hold; once it stops saturating both move again (so the hold is the saturation's, not a frozen law).

#include <string_view>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "controller/algorithms.hpp"
#include "test_support.hpp"

namespace cdcr::control::test {
namespace {

const model::NominalModel& nominal() {
  static const model::NominalModel m{model::NominalParams{}};
  return m;
}

/// A held tip 2 cm beside a fixed reference: every cycle asks for a large lateral force.
ControlInput held_input(double t_s) {
  ControlInput in;
  in.t_s = t_s;
  in.reference.p_m = Vec3(0.10, 0.0, 0.25);
  in.p_WT_m = in.reference.p_m + Vec3(0.0, 0.02, 0.0);
  return in;
}

YAML::Node ceiling(double max_tension_N) {
  YAML::Node controllers;
  controllers["allocation"]["max_tension_N"] = max_tension_N;
  return controllers;
}

struct Drift {
  int saturated_cycles = 0;
  double integral_change_cmps = 0;  ///< |z(end) - z(after the first cycle)|
  double weight_change = 0;         ///< ||W(end) - W(after the first cycle)||_F
};

Drift run_held(std::string_view algorithm, const YAML::Node& controllers, int cycles) {
  auto c = make_controller(algorithm);
  c->configure(nominal(), controllers);
  const double dt = 1e-3;
  ControlOutput out;
  c->activate(held_input(0.0), nullptr);
  Drift d;
  ControllerState first;
  for (int k = 0; k < cycles; ++k) {
    if (c->update(held_input(k * dt), dt, out) == UpdateStatus::kTensionSaturated) ++d.saturated_cycles;
    // The first cycle's integrand is applied by the second update: measure from the first on.
    if (k == 0) first = c->export_state();
  }
  const ControllerState last = c->export_state();
  d.integral_change_cmps = (last.integral_cmps - first.integral_cmps).norm();
  d.weight_change = (last.weights - first.weights).norm();
  return d;
}

class AntiWindup : public ::testing::TestWithParam<std::string_view> {};

TEST_P(AntiWindup, IntegralAndWeightsHoldWhileTheAllocationSaturates) {
  // A 4 N ceiling (2 N floor) cannot even hold the bent pose, let alone correct a 2 cm error.
  const Drift d = run_held(GetParam(), ceiling(4.0), 500);
  EXPECT_EQ(d.saturated_cycles, 500);
  EXPECT_EQ(d.integral_change_cmps, 0.0);
  EXPECT_EQ(d.weight_change, 0.0);
}

TEST_P(AntiWindup, IntegralAndWeightsMoveWhenTheAllocationDoesNotSaturate) {
  const Drift d = run_held(GetParam(), YAML::Node(), 500);
  EXPECT_EQ(d.saturated_cycles, 0);
  EXPECT_GT(d.integral_change_cmps, 0.1);  // the same 500 ms integrate phi1 lambda1(2 cm) and more
  if (GetParam() == "ann-fnitsmc") EXPECT_GT(d.weight_change, 1e-4);
}

INSTANTIATE_TEST_SUITE_P(SlidingModes, AntiWindup, ::testing::Values("fnitsmc", "ann-fnitsmc"),
                         [](const auto& info) { return info.param == "fnitsmc" ? "Fnitsmc" : "AnnFnitsmc"; });

}  // namespace
}  // namespace cdcr::control::test
