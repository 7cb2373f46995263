// The pipeline-delay count (CommandAge): each step's command traced back to the cycle of the sample
// it was computed from by the stamp the plant published, aged, and counted beyond the bound.

#include <gtest/gtest.h>

#include "plant/service/command_age.hpp"

namespace cdcr::plant_service {
namespace {

constexpr std::uint64_t stamp_of(std::uint64_t cycle) { return 1'000'000 * cycle + 17; }

TEST(CommandAge, StepsAreAgedByTheCycleOfTheSampleBehindTheirCommand) {
  CommandAge age(2);
  for (std::uint64_t k = 1; k <= 10; ++k) age.on_published(k, stamp_of(k));
  age.on_step(10, true, true, stamp_of(10));   // on time
  age.on_step(10, true, true, stamp_of(9));    // one stand-in
  age.on_step(10, true, true, stamp_of(8));    // at the bound
  age.on_step(10, true, true, stamp_of(7));    // beyond it
  age.on_step(10, true, true, stamp_of(2));    // far beyond: the last bucket
  const CommandAgeCounters& c = age.counters();
  EXPECT_EQ(c.steps_by_age[0], 1u);
  EXPECT_EQ(c.steps_by_age[1], 1u);
  EXPECT_EQ(c.steps_by_age[2], 1u);
  EXPECT_EQ(c.steps_by_age[3], 2u);
  EXPECT_EQ(c.beyond_delay_total, 2u);
  EXPECT_EQ(c.unknown_origin_total, 0u);
}

TEST(CommandAge, FailsafeMissingAndForgedOriginsAreCountedApart) {
  CommandAge age(0);
  for (std::uint64_t k = 1; k <= 3; ++k) age.on_published(k, stamp_of(k));
  age.on_step(1, false, false, 0);              // nothing received yet
  age.on_step(2, true, false, stamp_of(2));     // the bridge's failsafe
  age.on_step(3, true, true, 12345);            // a stamp the plant never published
  age.on_step(3, true, true, 0);
  const CommandAgeCounters& c = age.counters();
  EXPECT_EQ(c.without_command_total, 1u);
  EXPECT_EQ(c.failsafe_total, 1u);
  EXPECT_EQ(c.unknown_origin_total, 2u);
  EXPECT_EQ(c.beyond_delay_total, 2u);   // an unknown origin cannot be shown within the bound
  for (const std::uint64_t n : c.steps_by_age) EXPECT_EQ(n, 0u);
}

TEST(CommandAge, OnlyTheLastHistoryCyclesAreKnown) {
  CommandAge age(2);
  const std::uint64_t last = 3 * CommandAge::kHistory;
  for (std::uint64_t k = 1; k <= last; ++k) age.on_published(k, stamp_of(k));
  EXPECT_EQ(age.cycle_of(stamp_of(last)), last);
  EXPECT_EQ(age.cycle_of(stamp_of(last - CommandAge::kHistory + 1)), last - CommandAge::kHistory + 1);
  EXPECT_EQ(age.cycle_of(stamp_of(last - CommandAge::kHistory)), 0u);   // overwritten
}

}  // namespace
}  // namespace cdcr::plant_service
