// ControllerCycle::step() allocates nothing after start-up, across a switch (handover), a rejected
// reference, an idle reference and a gap: global operator new counted (as controller/test's
// no_alloc_test) and Eigen's malloc check off. Its own executable: the replaced operator new
// affects nothing else.

#include <limits>

#include <gtest/gtest.h>

#include "controller/test/allocation_counter.hpp"
#include "cycle_harness.hpp"

namespace cdcr::control::service_test {
namespace {

TEST(ControllerCycleRealTime, StepDoesNotAllocate) {
  const auto config = ControllerServiceConfig::from_yaml(YAML::Node(), "defaults");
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
    long allocations = 0;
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
      const long before = cdcr::test::allocation_count();
      Eigen::internal::set_is_malloc_allowed(false);
      if (!gap) {
        a.step(k, &tip, &ref, &motor, &rig.active(), cmd_a);
        b.step(k, k == 1000 ? nullptr : &tip, &ref, &motor, &rig.active(), cmd_b);   // a given-up cycle
        steps += 2;
      }
      Eigen::internal::set_is_malloc_allowed(true);
      allocations += cdcr::test::allocation_count() - before;
      const bool use_b = k >= 500 && cmd_b.role() == msg::ROLE_ACTIVE;
      if (gap)
        rig.hold(k);
      else
        rig.apply(k, use_b ? cmd_b : cmd_a);
    }
    EXPECT_EQ(allocations, 0) << algo;
    EXPECT_EQ(steps, 2 * 1199);
    EXPECT_GE(b.counters().handovers_total, 2u) << algo;   // the switch and the gap
    EXPECT_EQ(a.counters().rejected_references_total, 1u) << algo;
  }
}

}  // namespace
}  // namespace cdcr::control::service_test
