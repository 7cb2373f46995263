// The hot path allocates nothing: 1000 update() calls per algorithm with Eigen's malloc check off AND
// a global operator new counter. Its own executable, so the replaced operator new affects nothing else.

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "controller/controller.hpp"
#include "controller/test/allocation_counter.hpp"
#include "model/nominal_model.hpp"

namespace cdcr::control {
namespace {

TEST(ControllerRealTime, UpdateDoesNotAllocate) {
  const model::NominalModel model{model::NominalParams{}};
  for (std::string_view algo : kAlgorithms) {
    auto ctrl = make_controller(algo);
    ctrl->configure(model, YAML::Node{});
    ControlInput in;
    in.reference.p_m << 0.2, 0.0, 0.1;
    in.reference.v_mps << 0.0, 0.0126, 0.0;
    in.p_WT_m = in.reference.p_m + Vec3(0.004, -0.002, 0.001);
    ControlOutput out;
    const ControllerState handover = [&] {
      ctrl->activate(in, nullptr);
      ctrl->update(in, 1e-3, out);
      return ctrl->export_state();
    }();

    const long before = cdcr::test::allocation_count();
    Eigen::internal::set_is_malloc_allowed(false);
    ctrl->deactivate();
    ctrl->activate(in, &handover);
    int ok = 0;
    for (int k = 0; k < 1000; ++k) {
      in.t_s = k * 1e-3;
      in.p_WT_m.y() += 1e-6;  // moving feedback so every branch of the law runs
      in.v_WT_mps.x() = 1e-3 * std::sin(0.01 * k);
      ok += ctrl->update(in, 1e-3, out) == UpdateStatus::kOk;
    }
    const ControllerState s = ctrl->export_state();
    Eigen::internal::set_is_malloc_allowed(true);
    const long after = cdcr::test::allocation_count();
    EXPECT_EQ(after - before, 0) << algo;
    EXPECT_EQ(ok, 1000) << algo;
    EXPECT_TRUE(s.valid);
  }
}

}  // namespace
}  // namespace cdcr::control
