// The hot path allocates nothing: 1000 update() calls per algorithm (and a re-activation with a
// handover) counted by the malloc interposer, which sees Eigen's heap and operator new alike in every
// build type (Eigen's own malloc check is an assert, compiled out under NDEBUG). Its own executable,
// so the interposed malloc affects nothing else.

#include <gtest/gtest.h>

#include "controller/controller.hpp"
#include "controller/controller_params.hpp"
#include "model/nominal_model.hpp"
#include "tests/support/malloc_counter.hpp"

namespace cdcr::control {
namespace {

// The check can fail: a dynamic-size Eigen vector made in the counted scope is seen.
TEST(ControllerRealTime, CounterSeesEigenHeapAllocations) {
  ASSERT_TRUE(test::malloc_counting_supported());
  test::MallocCounter counter;
  Eigen::VectorXd v = Eigen::VectorXd::LinSpaced(64, 0.0, 1.0);
  EXPECT_GT(v.sum(), 0.0);
  EXPECT_GE(counter.count(), 1u);
}

TEST(ControllerRealTime, UpdateDoesNotAllocate) {
  ASSERT_TRUE(test::malloc_counting_supported());
  const model::NominalModel model{model::NominalParams{}};
  for (std::string_view algo : kAlgorithms) {
    auto ctrl = make_controller(algo);
    ctrl->configure(model, ControllersParams{});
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

    int ok = 0;
    ControllerState s;
    std::uint64_t allocations = 0;
    {
      test::MallocCounter counter;
      Eigen::internal::set_is_malloc_allowed(false);
      ctrl->deactivate();
      ctrl->activate(in, &handover);
      for (int k = 0; k < 1000; ++k) {
        in.t_s = k * 1e-3;
        in.p_WT_m.y() += 1e-6;  // moving feedback so every branch of the law runs
        in.v_WT_mps.x() = 1e-3 * std::sin(0.01 * k);
        ok += ctrl->update(in, 1e-3, out) == UpdateStatus::kOk;
      }
      s = ctrl->export_state();
      Eigen::internal::set_is_malloc_allowed(true);
      allocations = counter.count();
    }
    EXPECT_EQ(allocations, 0u) << algo;
    EXPECT_EQ(ok, 1000) << algo;
    EXPECT_TRUE(s.valid);
  }
}

}  // namespace
}  // namespace cdcr::control
