// The input rule without DDS (dds::CycleJoin): complete, give up on a newer cycle, late
// samples, lockstep timeout, a restarted plant.

#include <gtest/gtest.h>

#include "services/cycle_guard.hpp"
#include "services/cycle_join.hpp"
#include "config/rate_limit.hpp"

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

// Issue 14: a dead supervisor made every lockstep cycle wait input_timeout_s for its reference.
TEST(CycleJoin, AnInputMissingFromCyclesInARowIsNotWaitedForUntilHeardAgain) {
  Join off;   // without set_silent_after: always waited for
  Join join;
  join.set_silent_after(3);
  for (Join* j : {&off, &join}) {
    for (std::uint64_t k = 1; k <= 3; ++k) {   // the reference (input 1) missing three cycles in a row
      j->store(0, k, 0);
      j->store(2, k, 0);
      EXPECT_FALSE(j->complete()) << "cycle " << k;
      j->clear();   // given up (timed out)
    }
  }
  EXPECT_EQ(off.silent(), 0u);
  EXPECT_EQ(join.silent(), 1u << 1);
  join.store(0, 4, 0);
  EXPECT_FALSE(join.complete());
  join.store(2, 4, 0);
  EXPECT_TRUE(join.complete()) << "cycle 4 does not wait for the silent reference";
  join.clear();
  join.heard(1);   // its sample of cycle 4 came, too late to store: waited for again
  EXPECT_EQ(join.silent(), 0u);
  join.store(0, 5, 0);
  join.store(2, 5, 0);
  EXPECT_FALSE(join.complete());
  join.store(1, 5, 0);
  EXPECT_TRUE(join.complete());
  join.clear();
  // Two misses in a row, then the input: the count starts over.
  for (std::uint64_t k = 6; k <= 7; ++k) {
    join.store(0, k, 0);
    join.store(2, k, 0);
    join.clear();
  }
  for (int i : {0, 1, 2}) join.store(i, 8, 0);
  join.clear();
  join.store(0, 9, 0);
  join.store(2, 9, 0);
  join.clear();
  EXPECT_EQ(join.silent(), 0u);
}

// Issue 14's wedge, reproduced at the join: one sample of cycle 1e15 (a forged reference) made the
// join take every real cycle after it for late. Through the guard it is dropped, and the real cycles
// go on.
TEST(CycleGuard, AForgedFarAheadCycleIsDroppedAndTheRealCyclesGoOn) {
  constexpr std::uint64_t kForged = 1'000'000'000'000'000ull;
  {
    CycleJoin<1> bare;   // what the services did before the guard
    bare.store(0, 10, 0);
    bare.clear();
    ASSERT_EQ(bare.offer(kForged), CycleJoin<1>::Offer::kStore);
    bare.store(0, kForged, 0);
    bare.clear();
    EXPECT_EQ(bare.offer(11), CycleJoin<1>::Offer::kLate);   // wedged
  }
  CycleGuard guard;
  CycleJoin<1> join;
  std::uint64_t emitted = 0;
  auto feed = [&](std::uint64_t k) {
    if (admit(guard, join, k) == CycleGuard::Verdict::kAhead) return false;
    if (join.offer(k) == CycleJoin<1>::Offer::kLate) return false;
    join.store(0, k, 0);
    join.clear();
    ++emitted;
    return true;
  };
  for (std::uint64_t k = 1; k <= 10; ++k) EXPECT_TRUE(feed(k));
  EXPECT_FALSE(feed(kForged));
  EXPECT_FALSE(feed(10 + CycleGuard::kMaxLeadCycles + 1));   // just beyond the lead
  for (std::uint64_t k = 11; k <= 50; ++k) EXPECT_TRUE(feed(k)) << k;
  EXPECT_EQ(emitted, 50u);
  EXPECT_EQ(guard.ahead_total(), 2u);
  EXPECT_EQ(guard.resyncs_total(), 0u);
  EXPECT_TRUE(feed(50 + CycleGuard::kMaxLeadCycles));   // a stall within the lead is a gap, not a forgery
}

TEST(CycleGuard, ARunOfConsecutiveCyclesResynchronisesAfterAForgedFirstSampleOrALongStall) {
  CycleGuard guard;
  CycleJoin<1> join;
  // The very first sample is trusted as it is, even a forged one; the real stream, all "old" to it,
  // is trusted again on its kResyncRun-th consecutive cycle, and the join forgets the forged cycle.
  EXPECT_EQ(admit(guard, join, 5'000'000), CycleGuard::Verdict::kTrusted);
  join.store(0, 5'000'000, 0);
  join.clear();
  std::uint64_t k = 100;
  for (int i = 1; i < CycleGuard::kResyncRun; ++i, ++k) EXPECT_EQ(admit(guard, join, k), CycleGuard::Verdict::kOld);
  EXPECT_EQ(admit(guard, join, k), CycleGuard::Verdict::kResync);
  EXPECT_EQ(join.offer(k), CycleJoin<1>::Offer::kStore);   // not late: the join was re-synchronised
  EXPECT_EQ(guard.newest(), k);
  // A stall longer than the lead (a process descheduled for 0.3 s): rejected until a run confirms it.
  std::uint64_t j = k + 300;
  for (int i = 1; i < CycleGuard::kResyncRun; ++i, ++j) EXPECT_EQ(guard.check(j), CycleGuard::Verdict::kAhead);
  EXPECT_EQ(guard.check(j), CycleGuard::Verdict::kResync);
  EXPECT_EQ(guard.resyncs_total(), 2u);
  // Scattered forged cycles never form a run.
  for (int i = 0; i < 3 * CycleGuard::kResyncRun; ++i) EXPECT_FALSE(CycleGuard::trusted(guard.check(j + 1000 + 2 * i)));
  EXPECT_TRUE(CycleGuard::trusted(guard.check(j + 1)));
}

TEST(CycleGuard, CycleOneIsARestartAndAForgedOneCostsOneSample) {
  CycleGuard guard;
  for (std::uint64_t k = 500; k <= 510; ++k) ASSERT_TRUE(CycleGuard::trusted(guard.check(k)));
  EXPECT_EQ(guard.check(1), CycleGuard::Verdict::kResync);   // a restarted plant
  EXPECT_EQ(guard.check(2), CycleGuard::Verdict::kTrusted);  // ... goes on from 1
  CycleGuard forged;
  for (std::uint64_t k = 500; k <= 510; ++k) ASSERT_TRUE(CycleGuard::trusted(forged.check(k)));
  EXPECT_EQ(forged.check(1), CycleGuard::Verdict::kResync);   // forged: indistinguishable at first
  EXPECT_EQ(forged.check(511), CycleGuard::Verdict::kTrusted);   // the real stream is trusted at once
  EXPECT_EQ(forged.check(512), CycleGuard::Verdict::kTrusted);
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
