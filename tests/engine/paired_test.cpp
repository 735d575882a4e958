// Paired statistics (engine/paired.h) against values worked by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/paired.h"
#include "kernels/rng.h"

namespace imr::engine {
namespace {

// 2 P(X <= min(b, c)), X ~ Binomial(b + c, 1/2): 14 vs 2 is
// 2 (1 + 16 + 120) / 2^16; 0 vs 5 is 2 / 32; 3 vs 3 is capped at 1.
TEST(McNemar, ExactPOfSmallTables) {
  EXPECT_NEAR(mcnemar_exact_p(14, 2), 2.0 * 137 / 65536, 1e-15);
  EXPECT_NEAR(mcnemar_exact_p(2, 14), 2.0 * 137 / 65536, 1e-15);
  EXPECT_NEAR(mcnemar_exact_p(0, 5), 0.0625, 1e-15);
  EXPECT_NEAR(mcnemar_exact_p(1, 9), 2.0 * 11 / 1024, 1e-15);
  EXPECT_EQ(mcnemar_exact_p(3, 3), 1.0);
  EXPECT_EQ(mcnemar_exact_p(0, 0), 1.0);
  // The robust AFO against the NAFO on the default study (issue 20): 149
  // vs 550 discordant pairs, p of the order of 1e-55.
  const double p = mcnemar_exact_p(149, 550);
  EXPECT_GT(std::log10(p), -57);
  EXPECT_LT(std::log10(p), -53);
}

// p = (0.01, 0.04, 0.03, 0.2): ranked 0.01, 0.03, 0.04, 0.2, times 4/rank
// 0.04, 0.06, 0.0533, 0.2, then the running minimum from the top.
TEST(BenjaminiHochberg, AdjustsInRankKeepingTheOrder) {
  const std::vector<double> q = benjamini_hochberg({0.01, 0.04, 0.03, 0.2});
  ASSERT_EQ(q.size(), 4u);
  EXPECT_NEAR(q[0], 0.04, 1e-15);
  EXPECT_NEAR(q[1], 0.04 * 4 / 3, 1e-15);
  EXPECT_NEAR(q[2], 0.04 * 4 / 3, 1e-15);
  EXPECT_NEAR(q[3], 0.2, 1e-15);
  EXPECT_EQ(benjamini_hochberg({0.9, 0.8})[0], 0.9);
  EXPECT_TRUE(benjamini_hochberg({}).empty());
}

// A known binomial: 400 machines failing under A alone with probability
// 0.3, one cell: the difference is the fraction, and its interval is about
// +-1.96 sqrt(0.3 0.7 / 400) = +-0.045 around it.
TEST(ClusteredDifference, TheIntervalOfAKnownBinomial) {
  std::vector<double> d;
  for (std::size_t s = 0; s < 400; ++s) d.push_back(uniform01(stream_key(5, s), 0) < 0.3 ? 1.0 : 0.0);
  double k = 0;
  for (double x : d) k += x;
  const PairedDifference r = clustered_difference(d, 1, 2000, 17);
  EXPECT_DOUBLE_EQ(r.difference, k / 400);
  const double half = 1.96 * std::sqrt(r.difference * (1 - r.difference) / 400);
  EXPECT_NEAR(r.lo, r.difference - half, 0.01);
  EXPECT_NEAR(r.hi, r.difference + half, 0.01);
  // Machines alike: no spread; cells divide the sums.
  const PairedDifference same = clustered_difference(std::vector<double>(10, 3.0), 6, 100, 1);
  EXPECT_DOUBLE_EQ(same.difference, 0.5);
  EXPECT_DOUBLE_EQ(same.lo, 0.5);
  EXPECT_DOUBLE_EQ(same.hi, 0.5);
}

}  // namespace
}  // namespace imr::engine
