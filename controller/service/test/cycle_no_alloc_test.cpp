// ControllerCycle::step() allocates nothing after start-up, across a switch (handover), a rejected
// reference, an idle reference and a gap: global operator new counted (as controller/test's
// no_alloc_test) and Eigen's malloc check off. Its own executable: the replaced operator new
// affects nothing else.

#include <atomic>
#include <cstdlib>
#include <limits>
#include <new>

#include <gtest/gtest.h>

#include "cycle_harness.hpp"

namespace {
std::atomic<long> g_allocations{0};
void* counted_malloc(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void counted_free(void* p) noexcept {
  if (p != nullptr) g_allocations.fetch_add(1, std::memory_order_relaxed);
  std::free(p);
}
}  // namespace

void* operator new(std::size_t size) { return counted_malloc(size); }
void* operator new[](std::size_t size) { return counted_malloc(size); }
void operator delete(void* p) noexcept { counted_free(p); }
void operator delete[](void* p) noexcept { counted_free(p); }
void operator delete(void* p, std::size_t) noexcept { counted_free(p); }
void operator delete[](void* p, std::size_t) noexcept { counted_free(p); }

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
      const long before = g_allocations.load();
      Eigen::internal::set_is_malloc_allowed(false);
      if (!gap) {
        a.step(k, &tip, &ref, &motor, &rig.active(), cmd_a);
        b.step(k, k == 1000 ? nullptr : &tip, &ref, &motor, &rig.active(), cmd_b);   // a given-up cycle
        steps += 2;
      }
      Eigen::internal::set_is_malloc_allowed(true);
      allocations += g_allocations.load() - before;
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
