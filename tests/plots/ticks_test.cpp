#include "plots/ticks.h"

#include <gtest/gtest.h>

namespace imr::plots {
namespace {

TEST(Ticks, UnitRangeGetsTenthsOrFifths) {
  const Ticks ticks = nice_ticks(0, 1, 6);
  ASSERT_EQ(ticks.values.size(), 6u);
  EXPECT_DOUBLE_EQ(ticks.step, 0.2);
  EXPECT_DOUBLE_EQ(ticks.values.front(), 0);
  EXPECT_DOUBLE_EQ(ticks.values.back(), 1);
}

TEST(Ticks, SymmetricRangeHitsZeroExactly) {
  const Ticks ticks = nice_ticks(-1.05, 1.05, 5);
  bool has_zero = false;
  for (double v : ticks.values) has_zero |= v == 0.0;
  EXPECT_TRUE(has_zero);
  EXPECT_LE(ticks.values.size(), 5u);
}

TEST(Ticks, NeverMoreThanAsked) {
  for (int count = 2; count < 12; ++count)
    EXPECT_LE(static_cast<int>(nice_ticks(-3.7, 12.9, count).values.size()), count) << count;
}

TEST(Ticks, NegativeLabelsUseTheTrueMinusSign) {
  EXPECT_EQ(format_tick(-0.5, 0.25), "\u22120.50");
  EXPECT_EQ(format_tick(-2, 1), "\u22122");
}

TEST(Ticks, ZeroIsNeverNegative) { EXPECT_EQ(format_tick(-0.0, 0.5), "0.0"); }

TEST(Ticks, DecimalsFollowTheStep) {
  EXPECT_EQ(format_tick(0.75, 0.25), "0.75");
  EXPECT_EQ(format_tick(10, 5), "10");
  EXPECT_EQ(format_tick(0.2, 0.2), "0.2");
}

}  // namespace
}  // namespace imr::plots
