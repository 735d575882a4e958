// Sequential sampling (adaptive.sequential, engine/sequential.h): the exact
// interval against binomial tails summed here, the stopping rule against
// its definition at the levels, and whole runs: a sequential row is the
// dense run's first n samples with n where the rule stops, its verdicts
// agree with the dense run's, and its files do not depend on threads,
// lanes, shards or a kill -9 and resume.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "engine/sequential.h"

namespace {

namespace fs = std::filesystem;
using imr::engine::clopper_pearson95;
using imr::engine::decided;
using imr::engine::fewest_deciding;
using imr::engine::samples_used;
using imr::test::read_csv;
using imr::test::read_file;
using imr::test::run_imrobust;
using imr::test::write_file;

// P(X <= k), X ~ Binomial(n, p), summed term by term in long double.
long double binomial_cdf(int k, int n, long double p) {
  long double sum = 0;
  for (int j = 0; j <= k; ++j) {
    const long double log_term = std::lgamma((long double)n + 1) - std::lgamma((long double)j + 1) -
                                 std::lgamma((long double)(n - j) + 1) + j * std::log(p) + (n - j) * std::log1p(-p);
    sum += std::exp(log_term);
  }
  return sum;
}

TEST(Sequential, ClopperPearsonBoundsAreWhereTheBinomialTailsAre2Point5Percent) {
  for (int n : {1, 5, 6, 8, 32, 100, 1000})
    for (int k = 0; k <= n; k += std::max(1, n / 7)) {
      double lo = 0, hi = 0;
      clopper_pearson95(k, n, lo, hi);
      if (k == 0) {
        EXPECT_EQ(lo, 0);
        EXPECT_NEAR(hi, 1 - std::pow(0.025, 1.0 / n), 1e-12) << n;
      } else {
        EXPECT_NEAR(double(1 - binomial_cdf(k - 1, n, lo)), 0.025, 1e-9) << k << " of " << n;  // P(X >= k; lo)
      }
      if (k == n) {
        EXPECT_EQ(hi, 1);
        EXPECT_NEAR(lo, std::pow(0.025, 1.0 / n), 1e-12) << n;
      } else {
        EXPECT_NEAR(double(binomial_cdf(k, n, hi)), 0.025, 1e-9) << k << " of " << n;  // P(X <= k; hi)
      }
      double lo2 = 0, hi2 = 0;
      clopper_pearson95(n - k, n, lo2, hi2);
      EXPECT_NEAR(lo, 1 - hi2, 1e-12);
    }
  // A textbook value: 3 of 10 gives [0.0667, 0.6525].
  double lo = 0, hi = 0;
  clopper_pearson95(3, 10, lo, hi);
  EXPECT_NEAR(lo, 0.06673951, 1e-7);
  EXPECT_NEAR(hi, 0.65245285, 1e-7);
}

// The rule's definition at the levels, without inverting anything: the
// interval lies above L when P(X >= k; L) < 0.025, below when P(X <= k; L) < 0.025.
bool decided_at_levels(int k, int n, const std::vector<double>& levels) {
  for (double level : levels) {
    const bool above = k > 0 && 1 - binomial_cdf(k - 1, n, level) < 0.025L;
    const bool below = binomial_cdf(k, n, level) < 0.025L;
    if (!above && !below) return false;
  }
  return true;
}

int stopping_time(const std::vector<bool>& unstable, int round, const std::vector<double>& levels) {
  int k = 0;
  for (int n = 1; n <= int(unstable.size()); ++n) {
    k += unstable[std::size_t(n - 1)];
    if ((n % round == 0 || n == int(unstable.size())) && decided_at_levels(k, n, levels)) return n;
  }
  return int(unstable.size());
}

TEST(Sequential, StopsAtTheFirstRoundWhoseIntervalHoldsNoLevel) {
  const std::vector<double> half{0.5}, two{0.05, 0.5};
  EXPECT_EQ(fewest_deciding(half), 6);   // 0 of 6: upper bound 0.459
  EXPECT_EQ(fewest_deciding(two), 72);   // 0 of 72: upper bound 0.0499
  EXPECT_EQ(fewest_deciding({0.95}), 72);
  EXPECT_TRUE(decided(0, 6, half));
  EXPECT_FALSE(decided(0, 5, half));
  EXPECT_FALSE(decided(0, 71, two));
  EXPECT_TRUE(decided(0, 72, two));

  // Outcome sequences: all stable, all unstable, a boundary cell, rare
  // failures, against the definition; a pseudo-random family at several p.
  std::vector<std::vector<bool>> seqs = {std::vector<bool>(32, false), std::vector<bool>(32, true)};
  std::vector<bool> alternate(64);
  for (std::size_t i = 0; i < alternate.size(); ++i) alternate[i] = i % 2;
  seqs.push_back(alternate);
  std::vector<bool> rare(200, false);
  rare[3] = rare[90] = true;
  seqs.push_back(rare);
  std::uint64_t x = 12345;
  for (double p : {0.02, 0.2, 0.4, 0.6, 0.9})
    for (int rep = 0; rep < 4; ++rep) {
      std::vector<bool> s(96);
      for (std::size_t i = 0; i < s.size(); ++i) {
        x = x * 6364136223846793005ULL + 1442695040888963407ULL;
        s[i] = double(x >> 11) * 0x1.0p-53 < p;
      }
      seqs.push_back(s);
    }
  for (const auto& s : seqs)
    for (int round : {1, 6, 8, 13})
      for (const auto* levels : {&half, &two})
        EXPECT_EQ(samples_used(s, round, *levels), stopping_time(s, round, *levels)) << "round " << round;
  EXPECT_EQ(samples_used(seqs[0], 6, half), 6);
  EXPECT_EQ(samples_used(seqs[1], 8, half), 8);
  EXPECT_EQ(samples_used(seqs[2], 6, half), 64);  // half unstable: never decided
  EXPECT_EQ(samples_used(rare, 72, two), 144);    // 1 of 72 is not below 0.05; 2 of 144 is
}

// Low speed, regenerating and motoring: cells stable, unstable and between.
const char* const kStudy = R"(
[study]
name = "sequential"
[grid]
speed = [-0.05, 0.0, 0.05, 0.3]
torque = [-0.75, 0.5]
[mc]
samples = 24
seed = 5
[uncertainty]
Rs = { uniform = 0.4 }
Rr = { uniform = 0.4 }
[run]
duration = 0.6
[[observers]]
label = "classical"
k_c = 0.0
[[observers]]
label = "robust"
k_c = 6.0
k_f = "sign_hat"
filter = "s_omega"
)";

fs::path run_into(const fs::path& dir, const std::string& name, std::vector<std::string> extra) {
  std::vector<std::string> args = {"run", (dir / "study.toml").string(), "--out", (dir / name).string(), "--quiet",
                                   "--no-render"};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto r = run_imrobust(args);
  EXPECT_EQ(r.status, 0) << r.err;
  return dir / name;
}

const std::vector<std::string> kSequential = {"--set", "adaptive.sequential=true"};

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(Adaptive, SequentialRowsAreTheDenseRunsFirstSamples) {
  const fs::path dir = imr::test::scratch_dir();
  write_file(dir / "study.toml", kStudy);
  const fs::path dense = run_into(dir, "dense", {});
  const fs::path seq = run_into(dir, "seq", kSequential);
  // Each (observer, cell)'s outcomes in sample order, from the dense run.
  std::map<std::pair<std::string, std::string>, std::vector<bool>> outcomes;
  for (const auto& r : read_csv(dense / "instances.csv")) {
    if (r.at("observer") == "sensored") continue;
    const std::string o = r.at("outcome");
    outcomes[{r.at("observer"), r.at("cell")}].push_back(o == "oscillating" || o == "limit" || o == "diverged");
  }
  const auto dense_rows = read_csv(dense / "map.csv"), seq_rows = read_csv(seq / "map.csv");
  ASSERT_EQ(dense_rows.size(), seq_rows.size());
  int early = 0, several_rounds = 0, undecided_dense = 0;
  for (std::size_t i = 0; i < seq_rows.size(); ++i) {
    const auto &d = dense_rows[i], &s = seq_rows[i];
    ASSERT_EQ(d.at("observer"), s.at("observer"));
    const std::string cell = std::to_string(i % (seq_rows.size() / 2));
    const std::vector<bool>& seq_of = outcomes.at({s.at("observer"), cell});
    ASSERT_EQ(seq_of.size(), 24u);
    const int n = std::stoi(s.at("samples"));
    EXPECT_EQ(n, stopping_time(seq_of, 6, {0.5})) << "row " << i;
    int unstable = 0;
    for (int k = 0; k < n; ++k) unstable += seq_of[std::size_t(k)];
    EXPECT_EQ(std::stoi(s.at("unstable")), unstable) << "row " << i;
    early += n < 24;
    several_rounds += n > 6;
    const double dlo = std::stod(d.at("p_unstable_exact_lo")), dhi = std::stod(d.at("p_unstable_exact_hi"));
    if (dlo <= 0.5 && 0.5 <= dhi) {
      ++undecided_dense;
    } else {
      EXPECT_EQ(std::stod(d.at("p_unstable")) > 0.5, std::stod(s.at("p_unstable")) > 0.5) << "row " << i;
    }
  }
  // Not vacuous: rows stopped after one round, and rows needed more.
  EXPECT_GT(early, 0);
  EXPECT_GT(several_rounds, 0);
  std::cout << early << " of " << seq_rows.size() << " rows stopped early, " << several_rounds
            << " took more than one round, " << undecided_dense << " are undecided at 24 samples\n";
  // The manifest counts the instances used and the dense ones.
  const auto m = nlohmann::json::parse(read_file(seq / "manifest.json"));
  long long used = 0;
  for (const auto& r : seq_rows) used += std::stoll(r.at("samples"));
  EXPECT_EQ(m["counts"]["instances"].get<long long>(), used);
  EXPECT_EQ(m["counts"]["instances_dense"].get<long long>(), 2 * 8 * 24);
  EXPECT_LT(m["counts"]["instance_steps"].get<long long>(), m["counts"]["instance_steps_dense"].get<long long>());
  // instances.csv has the used samples only.
  EXPECT_EQ(read_csv(seq / "instances.csv").size(), std::size_t(used) + 8);
}

void expect_same_files(const fs::path& a, const fs::path& b) {
  for (const char* f : {"map.csv", "samples.csv", "instances.csv"}) {
    ASSERT_TRUE(fs::exists(b / f)) << (b / f);
    EXPECT_TRUE(read_file(a / f) == read_file(b / f)) << f << " differs between " << a << " and " << b;
  }
  EXPECT_EQ(imr::test::manifest_of_results(a), imr::test::manifest_of_results(b));
}

TEST(Adaptive, FilesDoNotDependOnThreadsLanesOrShards) {
  const fs::path dir = imr::test::scratch_dir();
  write_file(dir / "study.toml", kStudy);
  const fs::path ref = run_into(dir, "t2", with(kSequential, {"--threads", "2"}));
  expect_same_files(ref, run_into(dir, "t1", with(kSequential, {"--threads", "1"})));
  expect_same_files(ref, run_into(dir, "w16", with(kSequential, {"--set", "run.lanes=16"})));
  expect_same_files(ref, run_into(dir, "w1", with(kSequential, {"--set", "run.lanes=1"})));
  for (int k = 1; k <= 3; ++k)
    run_into(dir, "shard" + std::to_string(k), with(kSequential, {"--shard", std::to_string(k) + "/3"}));
  const auto m = run_imrobust({"merge", (dir / "shard3").string(), (dir / "shard1").string(), (dir / "shard2").string(),
                               "--out", (dir / "merged").string(), "--quiet", "--no-render"});
  ASSERT_EQ(m.status, 0) << m.err;
  expect_same_files(ref, dir / "merged");
}

std::size_t record_count(const fs::path& dir) { return imr::test::record_count(dir / "cells.jsonl"); }

TEST(Adaptive, KillNineThenResumeGivesTheFilesOfOneRun) {
  const fs::path dir = imr::test::scratch_dir();
  // Longer, so the kill lands mid-run.
  std::string text = kStudy;
  text.replace(text.find("duration = 0.6"), 14, "duration = 4.0");
  text.replace(text.find("speed = [-0.05, 0.0, 0.05, 0.3]"), 31, "speed = [-0.1, -0.05, 0.0, 0.05, 0.1, 0.2, 0.3, 0.5]");
  write_file(dir / "study.toml", text);
  const fs::path out = dir / "out";
  std::vector<std::string> args = {"run", (dir / "study.toml").string(), "--out", out.string(), "--quiet",
                                   "--no-render", "--threads", "2"};
  args.insert(args.end(), kSequential.begin(), kSequential.end());
  const int pid = imr::test::spawn_imrobust(args, dir / "stdout", dir / "stderr");
  ASSERT_GT(pid, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (record_count(out) < 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  EXPECT_EQ(imr::test::wait_imrobust(pid), -SIGKILL);
  const std::size_t kept = record_count(out);
  ASSERT_GE(kept, 2u);
  ASSERT_LT(kept, 16u) << "the run finished before the kill";
  args.push_back("--resume");
  const auto r = run_imrobust(args);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(read_file(out / "manifest.json"))["run"]["cells_computed"].get<std::size_t>(),
            16 - kept);
  expect_same_files(run_into(dir, "ref", kSequential), out);
}

// A plane with a boundary, refined from every 4th speed and torque.
const char* const kPlane = R"(
[study]
name = "refined"
[grid]
speed = { from = -0.2, to = 0.2, steps = 9 }
torque = { from = -0.8, to = 0.8, steps = 9 }
[mc]
samples = 8
seed = 2
[uncertainty]
Rs = { uniform = 0.3 }
Rr = { uniform = 0.3 }
[run]
duration = 0.5
[[observers]]
label = "classical"
k_c = 0.0
)";

TEST(Adaptive, ARefinedMapIsTheDenseMapWhereComputedAndAgreesWhereFilled) {
  const fs::path dir = imr::test::scratch_dir();
  write_file(dir / "study.toml", kPlane);
  const fs::path dense = run_into(dir, "dense", {});
  const std::vector<std::string> refined_args = {"--set", "adaptive.coarse=2"};
  const fs::path refined = run_into(dir, "refined", refined_args);
  const auto d = read_csv(dense / "map.csv"), r = read_csv(refined / "map.csv");
  ASSERT_EQ(d.size(), 81u);
  ASSERT_EQ(r.size(), 81u);
  int computed = 0, filled = 0, differ = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    ASSERT_EQ(d[i].at("speed"), r[i].at("speed"));
    ASSERT_EQ(d[i].at("torque"), r[i].at("torque"));
    if (r[i].at("computed") == "1") {
      ++computed;
      EXPECT_EQ(r[i], d[i]) << "a computed row is the dense run's, row " << i;
    } else {
      ++filled;
      EXPECT_EQ(r[i].at("computed"), "0");
      // Filled with a computed cell's statistics: that cell's own row.
      const std::size_t from = std::stoul(r[i].at("filled_from"));
      EXPECT_EQ(r[i].at("p_unstable"), d[from].at("p_unstable"));
      EXPECT_EQ(r[from].at("computed"), "1");
      differ += (std::stod(r[i].at("p_unstable")) > 0.5) != (std::stod(d[i].at("p_unstable")) > 0.5);
    }
  }
  std::cout << computed << " of 81 cells computed, " << filled << " filled, " << differ << " filled verdicts differ\n";
  EXPECT_GT(filled, 0);
  EXPECT_GT(computed, 9);  // more than the coarse 3 x 3: the boundary was refined
  EXPECT_LE(differ, 2);
  const auto m = nlohmann::json::parse(read_file(refined / "manifest.json"));
  EXPECT_TRUE(m["complete"].get<bool>());
  EXPECT_EQ(m["counts"]["cells_computed"].get<int>(), computed);
  EXPECT_EQ(m["counts"]["cells_filled"].get<int>(), filled);
  EXPECT_EQ(m["counts"]["instances"].get<int>(), computed * 8);
  EXPECT_EQ(record_count(refined), std::size_t(computed));
  // The same command again: complete, rewritten from the records.
  const auto again = run_imrobust({"run", (dir / "study.toml").string(), "--out", refined.string(), "--no-render",
                                   "--set", "adaptive.coarse=2"});
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_NE(again.err.find("complete results"), std::string::npos) << again.err;
  // A crash after three records, then --resume: the files of one run.
  const std::string text = read_file(refined / "cells.jsonl");
  std::size_t end = 0;
  for (int k = 0; k <= 3; ++k) end = text.find('\n', end) + 1;
  const fs::path crashed = dir / "crashed";
  fs::create_directories(crashed);
  write_file(crashed / "cells.jsonl", text.substr(0, end));
  const fs::path resumed = run_into(dir, "crashed", with(refined_args, {"--resume"}));
  expect_same_files(refined, resumed);
  // Sequential and refined together, any thread count or lane width.
  const std::vector<std::string> both = {"--set", "adaptive.coarse=2", "--set", "adaptive.sequential=true"};
  expect_same_files(run_into(dir, "both1", with(both, {"--threads", "1"})),
                    run_into(dir, "both16", with(both, {"--set", "run.lanes=16"})));
  // Two shards run at once, each reading the other's verdicts between
  // levels (--peers): merged, the files of one run.
  std::vector<int> pids;
  for (int k = 1; k <= 2; ++k) {
    const std::string me = std::to_string(k), other = std::to_string(3 - k);
    pids.push_back(imr::test::spawn_imrobust(
        {"run", (dir / "study.toml").string(), "--out", (dir / ("shard" + me)).string(), "--quiet", "--no-render",
         "--threads", "1", "--set", "adaptive.coarse=2", "--shard", me + "/2", "--peers", (dir / ("shard" + other)).string()},
        dir / ("shard" + me + ".out"), dir / ("shard" + me + ".err")));
  }
  for (int pid : pids) EXPECT_EQ(imr::test::wait_imrobust(pid), 0);
  const auto merged = run_imrobust({"merge", (dir / "shard2").string(), (dir / "shard1").string(), "--out",
                                    (dir / "merged").string(), "--quiet", "--no-render"});
  ASSERT_EQ(merged.status, 0) << merged.err;
  expect_same_files(refined, dir / "merged");
  // A shard without its peers cannot see their verdicts: refused, nothing run.
  const auto shard = run_imrobust({"run", (dir / "study.toml").string(), "--out", (dir / "s").string(), "--quiet",
                                   "--set", "adaptive.coarse=2", "--shard", "1/2"});
  EXPECT_EQ(shard.status, 2);
  EXPECT_NE(shard.err.find("--peers"), std::string::npos) << shard.err;
  EXPECT_FALSE(fs::exists(dir / "s" / "cells.jsonl"));
}

}  // namespace
