// The wall-clock budget's rule (wall_clock_budget.hpp): room is kept for twice the slowest of the last
// ten steps plus the last output and checkpoint writes (twice the output before the first checkpoint).
#include "granular_isph/wall_clock_budget.hpp"

#include <gtest/gtest.h>

using namespace granular_isph;

TEST(WallClockBudget, NoLimitAlwaysHasRoom) {
  WallClockBudget b(0.0, 100.0);
  b.recordStep(50.0);
  EXPECT_FALSE(b.limited());
  EXPECT_TRUE(b.roomForAnotherStep(1e9));
}

TEST(WallClockBudget, ReserveIsTwiceTheSlowestRecentStepPlusTheWrites) {
  WallClockBudget b(60.0, 10.0); // started at t = 10 s of the clock, 60 s allowed
  b.recordOutput(1.0);
  EXPECT_DOUBLE_EQ(b.reserve(), 1.0 + 2.0); // no step yet; no checkpoint yet: twice the output
  for (double s : {2.0, 3.0, 2.5}) b.recordStep(s);
  b.recordCheckpoint(1.5);
  EXPECT_DOUBLE_EQ(b.reserve(), 2 * 3.0 + 1.0 + 1.5);
  EXPECT_DOUBLE_EQ(b.elapsed(40.0), 30.0);
  // 8.5 s in hand: room while elapsed <= 51.5 s, i.e. up to t = 61.5 s of the clock
  EXPECT_TRUE(b.roomForAnotherStep(61.5));
  EXPECT_FALSE(b.roomForAnotherStep(61.6));
}

TEST(WallClockBudget, OnlyTheLastTenStepsCount) {
  WallClockBudget b(100.0, 0.0);
  b.recordStep(20.0); // the first steps are slow (first touch of the arrays), then it settles
  for (int k = 0; k < 9; ++k) b.recordStep(1.0);
  EXPECT_DOUBLE_EQ(b.reserve(), 2 * 20.0);
  b.recordStep(1.0); // pushes the slow step out of the window
  EXPECT_DOUBLE_EQ(b.reserve(), 2 * 1.0);
}
