// Paired statistics (engine/paired.h) against values worked by hand, and
// imrobust compare against the instances it pairs.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "cli_support.h"
#include "engine/paired.h"
#include "test_studies.h"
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

// Pairs of one machine go together. Ten machines at 100 cells, five of them
// unstable at every cell: Wilson, taking the 1,000 pairs as independent,
// gives 0.5 +- 0.031; resampling machines, 0.5 +- 1.96 sqrt(0.25 / 10) =
// +- 0.31 (the percentiles of k/10, k ~ Binomial(10, 1/2): 0.2 and 0.8).
TEST(ClusteredFraction, MachinesResampledWholeWidenTheInterval) {
  std::vector<double> u, n;
  for (int s = 0; s < 10; ++s) u.push_back(s < 5 ? 100 : 0), n.push_back(100);
  const ClusteredFraction f = clustered_fraction(u, n, 2000, 3);
  EXPECT_DOUBLE_EQ(f.fraction, 0.5);
  EXPECT_DOUBLE_EQ(f.lo, 0.2);
  EXPECT_DOUBLE_EQ(f.hi, 0.8);
  // Machines of unequal pairs (adaptive sampling): the pooled ratio.
  const ClusteredFraction r = clustered_fraction({1, 3}, {4, 4 + 4}, 0, 1);
  EXPECT_DOUBLE_EQ(r.fraction, 4.0 / 12);
  EXPECT_TRUE(std::isnan(clustered_fraction({}, {}, 10, 1).fraction));
}

}  // namespace
}  // namespace imr::engine

namespace imr::engine {
namespace {

namespace fs = std::filesystem;

// observers.csv's pairs are the instances of the feasible cells (counted
// here from instances.csv and map.csv); Wilson's interval is the formula's,
// and the machine bootstrap's holds the fraction and is wider, since the
// machines' outcomes are correlated across cells.
TEST(ObserversTable, PairsAreTheFeasibleInstancesWithBothIntervals) {
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "s.toml", "[grid]\nspeed = [0.0, 0.02, 0.05, 0.3]\ntorque = [-0.55, 0.5]\n[mc]\nsamples = 16\n"
                                   "[run]\nduration = 1.0\n[uncertainty]\nRs = { uniform = 0.1 }\n" +
                                       std::string(test::kRobustAfo));
  ASSERT_EQ(test::run_imrobust({"run", (dir / "s.toml").string(), "--out", (dir / "r").string(), "--quiet", "--no-render"})
                .status,
            0);
  std::set<std::pair<std::string, std::string>> feasible;
  for (const auto& r : test::read_csv(dir / "r" / "map.csv"))
    if (r.at("feasible") == "1") feasible.insert({r.at("speed"), r.at("torque")});
  int pairs = 0, unstable = 0;
  for (const auto& r : test::read_csv(dir / "r" / "instances.csv")) {
    if (r.at("observer") != "afo_robust" || !feasible.count({r.at("speed"), r.at("torque")})) continue;
    ++pairs;
    unstable += r.at("outcome") == "diverged" || r.at("outcome") == "oscillating" || r.at("outcome") == "limit";
  }
  const auto rows = test::read_csv(dir / "r" / "observers.csv");
  ASSERT_EQ(rows.size(), 1u);
  const auto& row = rows[0];
  EXPECT_EQ(row.at("pairs"), std::to_string(pairs));
  EXPECT_EQ(row.at("unstable_pairs"), std::to_string(unstable));
  ASSERT_GT(unstable, 0);
  ASSERT_LT(unstable, pairs);
  const double p = double(unstable) / pairs, z = 1.959963984540054, n = pairs;
  const double centre = (p + z * z / (2 * n)) / (1 + z * z / n),
               half = z * std::sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n);
  EXPECT_NEAR(std::stod(row.at("unstable_pair_fraction")), p, 1e-15);
  EXPECT_NEAR(std::stod(row.at("wilson_lo")), centre - half, 1e-12);
  EXPECT_NEAR(std::stod(row.at("wilson_hi")), centre + half, 1e-12);
  const double lo = std::stod(row.at("machine_bootstrap_lo")), hi = std::stod(row.at("machine_bootstrap_hi"));
  EXPECT_LE(lo, p);
  EXPECT_GE(hi, p);
  EXPECT_GT(hi - lo, 0.0);
}

// imrobust compare on a run of two observers: each cell's counts are the
// instances' (counted here from instances.csv), the same from two runs of
// one observer each; runs of other samples, or an unknown label, are
// refused with exit 2.
TEST(CompareCommand, CountsArePairedInstancesAndForeignRunsAreRefused) {
  const fs::path dir = test::scratch_dir();
  const std::string grid = "[grid]\nspeed = [0.0, 0.05, 0.3]\ntorque = [-0.55, 0.5]\n[mc]\nsamples = 12\nseed = 3\n"
                           "[run]\nduration = 1.0\n[uncertainty]\nRs = { uniform = 0.1 }\n";
  const std::string classical = "[[observers]]\nlabel = \"afo_classical\"\nkind = \"afo\"\nk_c = 0.0\n";
  test::write_file(dir / "both.toml", grid + test::kRobustAfo + classical);
  test::write_file(dir / "robust.toml", grid + test::kRobustAfo);
  test::write_file(dir / "classical.toml", grid + classical);
  for (const char* s : {"both", "robust", "classical"})
    ASSERT_EQ(test::run_imrobust({"run", (dir / (std::string(s) + ".toml")).string(), "--out", (dir / s).string(),
                                  "--quiet", "--no-render"})
                  .status,
              0);
  const auto one = test::run_imrobust({"compare", (dir / "both").string(), "--observers", "afo_robust", "afo_classical",
                                       "--out", (dir / "c1").string(), "--quiet", "--no-render"});
  ASSERT_EQ(one.status, 0) << one.err;
  // The counts by hand from instances.csv.
  std::map<std::pair<std::string, std::string>, std::map<std::string, bool>> robust, classical_u;
  for (const auto& r : test::read_csv(dir / "both" / "instances.csv")) {
    const bool u = r.at("outcome") == "diverged" || r.at("outcome") == "oscillating" || r.at("outcome") == "limit";
    if (r.at("observer") == "afo_robust") robust[{r.at("speed"), r.at("torque")}][r.at("sample")] = u;
    if (r.at("observer") == "afo_classical") classical_u[{r.at("speed"), r.at("torque")}][r.at("sample")] = u;
  }
  const auto rows = test::read_csv(dir / "c1" / "compare.csv");
  ASSERT_EQ(rows.size(), 6u);
  int discordant = 0;
  for (const auto& row : rows) {
    const auto key = std::make_pair(row.at("speed"), row.at("torque"));
    int only_a = 0, only_b = 0;
    for (const auto& [s, u] : robust.at(key)) {
      only_a += u && !classical_u.at(key).at(s);
      only_b += !u && classical_u.at(key).at(s);
    }
    EXPECT_EQ(row.at("only_a"), std::to_string(only_a)) << key.first << ", " << key.second;
    EXPECT_EQ(row.at("only_b"), std::to_string(only_b)) << key.first << ", " << key.second;
    EXPECT_NEAR(std::stod(row.at("p_mcnemar")), mcnemar_exact_p(only_a, only_b), 1e-12);
    discordant += only_a + only_b;
  }
  EXPECT_GT(discordant, 0);  // the classical AFO fails where the robust one holds, near zero speed
  // Two runs of one observer each: the same table.
  const auto two = test::run_imrobust({"compare", (dir / "robust").string(), (dir / "classical").string(), "--observers",
                                       "afo_robust", "afo_classical", "--out", (dir / "c2").string(), "--quiet", "--no-render"});
  ASSERT_EQ(two.status, 0) << two.err;
  EXPECT_EQ(test::read_file(dir / "c1" / "compare.csv"), test::read_file(dir / "c2" / "compare.csv"));
  // Other samples are other machines: refused.
  ASSERT_EQ(test::run_imrobust({"run", (dir / "classical.toml").string(), "--out", (dir / "seed9").string(), "--quiet",
                                "--no-render", "--set", "mc.seed=9"})
                .status,
            0);
  const auto foreign = test::run_imrobust({"compare", (dir / "robust").string(), (dir / "seed9").string(), "--observers",
                                           "afo_robust", "afo_classical", "--out", (dir / "c3").string()});
  EXPECT_EQ(foreign.status, 2);
  EXPECT_NE(foreign.err.find("the runs differ in [mc]"), std::string::npos) << foreign.err;
  EXPECT_FALSE(fs::exists(dir / "c3" / "compare.csv"));
  const auto unknown = test::run_imrobust({"compare", (dir / "both").string(), "--observers", "afo_robust", "nafo",
                                           "--out", (dir / "c4").string()});
  EXPECT_EQ(unknown.status, 2);
  EXPECT_NE(unknown.err.find("no instance of observer 'nafo'"), std::string::npos) << unknown.err;
}

}  // namespace
}  // namespace imr::engine
