// The input rule without DDS (dds::CycleJoin): complete, give up on a newer cycle, late
// samples, lockstep timeout, a restarted plant.

#include <gtest/gtest.h>

#include "services/cycle_join.hpp"
#include "services/rate_limit.hpp"

namespace cdcr::dds {
namespace {

using Join = CycleJoin<3>;

TEST(CycleJoin, CompletesWhenEveryInputOfTheCycleArrived) {
  Join j;
  EXPECT_EQ(j.offer(5), Join::Offer::kStore);
  j.store(0, 5, 100);
  j.store(2, 5, 110);
  EXPECT_FALSE(j.complete());
  EXPECT_EQ(j.offer(5), Join::Offer::kStore);
  j.store(1, 5, 120);
  EXPECT_TRUE(j.complete());
  EXPECT_EQ(j.cycle(), 5u);
  j.clear();
  EXPECT_FALSE(j.pending());
  EXPECT_EQ(j.offer(5), Join::Offer::kLate);   // a duplicate of an emitted cycle
  EXPECT_EQ(j.offer(4), Join::Offer::kLate);
  EXPECT_EQ(j.offer(6), Join::Offer::kStore);
}

TEST(CycleJoin, ANewerCycleGivesUpOnThePendingOne) {
  Join j;
  j.store(0, 7, 0);
  j.store(1, 7, 0);
  EXPECT_EQ(j.offer(8), Join::Offer::kGiveUpFirst);
  EXPECT_EQ(j.mask(), 0b011u);   // what the give-up is published with
  j.clear();
  j.store(2, 8, 0);
  EXPECT_EQ(j.cycle(), 8u);
  EXPECT_EQ(j.offer(7), Join::Offer::kLate);   // the given-up cycle's missing input, too late
}

TEST(CycleJoin, LacksOnlyTellsWhetherEveryMissingInputIsAmongTheGivenOnes) {
  Join j;
  EXPECT_FALSE(j.lacks_only(0b100u));   // nothing pending: nothing to poll for
  j.store(0, 4, 0);
  EXPECT_FALSE(j.lacks_only(0b100u));   // input 1 is missing too
  EXPECT_TRUE(j.lacks_only(0b110u));
  j.store(1, 4, 0);
  EXPECT_TRUE(j.lacks_only(0b100u));
  EXPECT_FALSE(j.lacks_only(0b010u));
  j.store(2, 4, 0);
  EXPECT_FALSE(j.lacks_only(0b111u));   // complete: nothing lacking
}

TEST(CycleJoin, TimesOutFromTheFirstInput) {
  Join j;
  EXPECT_FALSE(j.timed_out(1'000'000'000, 50));   // nothing pending
  j.store(1, 3, 1000);
  j.store(0, 3, 1040);
  EXPECT_FALSE(j.timed_out(1050, 50));
  EXPECT_EQ(j.time_left_ns(1030, 50), 20u);
  EXPECT_TRUE(j.timed_out(1051, 50));
}

TEST(CycleJoin, CycleOneAgainIsARestartedPlant) {
  Join j;
  for (std::uint64_t k = 1; k <= 10; ++k) {
    for (int i = 0; i < 3; ++i) j.store(i, k, 0);
    j.clear();
  }
  EXPECT_EQ(j.offer(1), Join::Offer::kStore);
  j.store(0, 1, 0);
  EXPECT_EQ(j.offer(1), Join::Offer::kStore);   // further inputs of the new cycle 1
  j.store(1, 1, 0);
  j.store(2, 1, 0);
  EXPECT_TRUE(j.complete());
  j.clear();
  EXPECT_EQ(j.offer(2), Join::Offer::kStore);
}

TEST(RateLimit, AtMostOncePerPeriodAndCountsTheRest) {
  RateLimit r(100);
  std::uint64_t suppressed = 99;
  EXPECT_TRUE(r.should_log(1000, suppressed));
  EXPECT_EQ(suppressed, 0u);
  EXPECT_FALSE(r.should_log(1050, suppressed));
  EXPECT_FALSE(r.should_log(1099, suppressed));
  EXPECT_TRUE(r.should_log(1100, suppressed));
  EXPECT_EQ(suppressed, 2u);
}

}  // namespace
}  // namespace cdcr::dds
