// ControllerCycle::step() allocates nothing after start-up, across a switch (handover), a rejected
// reference, an idle reference and a gap: every malloc counted (tests/support/malloc_counter.hpp, as
// controller/test's no_alloc_test). Its own executable: the interposed malloc affects nothing else.

#include <limits>

#include <gtest/gtest.h>

#include "cycle_harness.hpp"
#include "tests/support/malloc_counter.hpp"

namespace cdcr::control::service_test {
namespace {

TEST(ControllerCycleRealTime, StepDoesNotAllocate) {
  const auto config = ControllerServiceConfig{};
  for (std::string_view algo : kAlgorithms) {
    ControllerCycle a(algo, dds::controller_id_of("A"), config);
    ControllerCycle b("ann-fnitsmc", dds::controller_id_of("B"), config);
    Rig rig;
    rig.active().active_id(a.wire_id());
    rig.active().effective_cycle(1);
    msg::TipState tip;
    msg::Reference ref;
    msg::MotorState motor;
    msg::CableCmd cmd_a, cmd_b;
    std::uint64_t allocations = 0;
    int steps = 0;
    for (std::uint64_t k = 1; k <= 1200; ++k) {
      if (k == 400) {
        rig.active().active_id(b.wire_id());
        rig.active().effective_cycle(500);
      }
      rig.trajectory_id = (k >= 700 && k < 710) ? 0 : 1;   // idle, then a fresh activation
      rig.inputs(k, tip, ref, motor);
      if (k == 800) ref.p_WT_m()[0] = std::numeric_limits<double>::quiet_NaN();   // rogue reference
      const bool gap = k == 900;   // the cycle never reaches the controllers
      if (!gap) {
        cdcr::test::MallocCounter counter;
        a.step(k, &tip, &ref, &motor, &rig.active(), cmd_a);
        b.step(k, k == 1000 ? nullptr : &tip, &ref, &motor, &rig.active(), cmd_b);   // a given-up cycle
        allocations += counter.count();
        steps += 2;
      }
      const bool use_b = k >= 500 && cmd_b.role() == msg::ROLE_ACTIVE;
      if (gap)
        rig.hold(k);
      else
        rig.apply(k, use_b ? cmd_b : cmd_a);
    }
    EXPECT_EQ(allocations, 0u) << algo;
    EXPECT_EQ(steps, 2 * 1199);
    EXPECT_GE(b.counters().handovers_total, 2u) << algo;   // the switch and the gap
    EXPECT_EQ(a.counters().rejected_references_total, 1u) << algo;
  }
}

}  // namespace
}  // namespace cdcr::control::service_test
