// imrobust tune (engine/tune.h): the optimizer driver on functions with a
// known minimum, the linear inner loop against imrobust linearize's own
// count of the box's corners, the noise gain against a simulation with
// sensor noise, and the command from a study file to its Monte Carlo check.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "engine/map.h"
#include "engine/study.h"
#include "engine/tune.h"
#include "test_studies.h"

namespace imr::engine {
namespace {

namespace fs = std::filesystem;

TuneSpec two_keys(TuneSpec::Method m, int starts, int evaluations) {
  TuneSpec t;
  t.keys = {"a", "b"};
  t.lower = {-2, 0};
  t.upper = {3, 10};
  t.method = m;
  t.starts = starts;
  t.evaluations = evaluations;
  return t;
}

// (a - 1)^2 + ((b - 7) / 5)^2: the minimum at (1, 7), inside the bounds.
TuneScore bowl(const std::vector<double>& x) {
  TuneScore s;
  s.objective = (x[0] - 1) * (x[0] - 1) + (x[1] - 7) * (x[1] - 7) / 25;
  s.feasible = true;
  return s;
}

TEST(TuneOptimizer, EveryMethodFindsAKnownMinimumWithinItsBudget) {
  for (TuneSpec::Method m : {TuneSpec::Method::sbplx, TuneSpec::Method::neldermead, TuneSpec::Method::cobyla,
                             TuneSpec::Method::bobyqa, TuneSpec::Method::direct, TuneSpec::Method::crs2}) {
    SCOPED_TRACE(int(m));
    const TuneSpec t = two_keys(m, 2, 400);
    const TuneRun r = optimize_keys(t, {0, 2}, 5, bowl);
    ASSERT_FALSE(r.evaluations.empty());
    EXPECT_LE(r.evaluations.size(), 400u);
    const std::vector<double>& x = r.evaluations[r.best].x;
    EXPECT_NEAR(x[0], 1, 0.02);
    EXPECT_NEAR(x[1], 7, 0.1);
    // Every point within the bounds; the best is the lowest objective.
    for (const TuneEvaluation& e : r.evaluations) {
      EXPECT_GE(e.x[0], -2);
      EXPECT_LE(e.x[0], 3);
      EXPECT_GE(e.x[1], 0);
      EXPECT_LE(e.x[1], 10);
      EXPECT_GE(e.score.objective, r.evaluations[r.best].score.objective);
    }
    // Deterministic: the same list again.
    const TuneRun again = optimize_keys(t, {0, 2}, 5, bowl);
    ASSERT_EQ(again.evaluations.size(), r.evaluations.size());
    for (std::size_t k = 0; k < r.evaluations.size(); ++k) EXPECT_EQ(again.evaluations[k].x, r.evaluations[k].x);
  }
}

// A local method's first run starts at x0, the later ones elsewhere; the
// budget is shared among the starts; a stop ends the run with what was made.
TEST(TuneOptimizer, StartsShareTheBudgetAndAStopKeepsTheEvaluations) {
  const TuneSpec t = two_keys(TuneSpec::Method::sbplx, 3, 60);
  const TuneRun r = optimize_keys(t, {2.5, 9}, 1, bowl);
  ASSERT_FALSE(r.evaluations.empty());
  EXPECT_EQ(r.evaluations[0].x, (std::vector<double>{2.5, 9}));
  std::map<int, int> per_start;
  for (const TuneEvaluation& e : r.evaluations) ++per_start[e.start];
  EXPECT_EQ(per_start.size(), 3u);
  for (const auto& [s, n] : per_start) EXPECT_LE(n, 20) << s;
  EXPECT_NE(r.evaluations[std::size_t(per_start[0])].x, r.evaluations[0].x);
  std::atomic<bool> stop{false};
  int made = 0;
  const TuneRun cut = optimize_keys(t, {2.5, 9}, 1, [&](const std::vector<double>& x) {
    if (++made == 7) stop = true;
    return bowl(x);
  }, {}, &stop);
  EXPECT_TRUE(cut.interrupted);
  EXPECT_EQ(cut.evaluations.size(), 7u);
}

// An infeasible candidate scores above every feasible one.
TEST(TuneOptimizer, InfeasibleCandidatesLoseToFeasibleOnes) {
  const TuneSpec t = two_keys(TuneSpec::Method::sbplx, 1, 200);
  const TuneRun r = optimize_keys(t, {0, 2}, 1, [](const std::vector<double>& x) {
    TuneScore s = bowl(x);
    s.feasible = x[0] <= 0;  // the bowl's minimum is beyond the constraint: the best is on a = 0
    if (!s.feasible) s.objective += 10 + x[0];
    return s;
  });
  const TuneEvaluation& b = r.evaluations[r.best];
  EXPECT_TRUE(b.score.feasible);
  EXPECT_NEAR(b.x[0], 0, 0.02);
  EXPECT_NEAR(b.x[1], 7, 0.2);
}

const std::string kTuneGrid = R"(
[grid]
speed = [-0.03, 0.0, 0.02, 0.05, 0.1]
torque = [-0.75, -0.25, 0.5]
[mc]
samples = 8
[run]
duration = 1.0
[uncertainty]
Rs = { uniform = 0.1 }
Lm = { uniform = 0.03 }
)";

// The inner loop's count: a cell is not stable where some corner of the box
// is not. imrobust linearize counts the same drives another way: its
// parameter Monte Carlo over samples drawn from lists that cycle through
// the corners (model Rs 0.9, 1.1 against Lm 0.97, 1.03, and nominal).
TEST(TuneProblem, UnstableCellsAreLinearizesCornersCount) {
  const std::string text = kTuneGrid + test::kRobustAfo +
                           "[tune]\nkeys = [\"k_c\"]\nlower = [0]\nupper = [10]\n";
  const Study st = load_study("tune.toml", {}, text);
  const TuneProblem p(st);
  ASSERT_EQ(p.corners(), 5u);
  for (double kc : {0.0, 6.0}) {
    SCOPED_TRACE(kc);
    const TuneScore s = p.score({kc});
    const fs::path dir = test::scratch_dir();
    test::write_file(dir / "s.toml", text);
    const auto r = test::run_imrobust(
        {"linearize", (dir / "s.toml").string(), "--out", (dir / "lin").string(), "--quiet", "--no-render", "--set",
         "linear.analysis=\"closed_loop\"", "--set", "linear.monte_carlo=true", "--set", "mc.samples=5", "--set",
         "uncertainty.Rs={list = [1.0, 0.9, 1.1, 0.9, 1.1]}", "--set", "uncertainty.Lm={list = [1.0, 0.97, 0.97, 1.03, 1.03]}",
         "--set", "observers[afo_robust].k_c=" + std::to_string(kc)});
    ASSERT_EQ(r.status, 0) << r.err;
    int cells = 0, unstable = 0;
    for (const auto& row : test::read_csv(dir / "lin" / "linear_map.csv")) {
      if (row.at("class") == "out_of_range") continue;
      ++cells;
      unstable += row.at("mc_not_stable") != "0";
    }
    EXPECT_EQ(s.cells, cells);
    EXPECT_EQ(s.unstable_cells, unstable);
    // The classical AFO loses low-speed regeneration at rated torque (0.1-0.2 p.u.); the robust one holds.
    EXPECT_EQ(s.rated_stable, kc > 0);
    EXPECT_EQ(std::isfinite(s.noise_gain), kc > 0);
  }
}

// A key that takes a number or a name (filter_bandwidth, "laboratory" by
// the rules here) starts from its number in force, 0.01 a3, and the drive
// there is the study's: the same score as tuning another key from its value.
TEST(TuneProblem, ANamedBandwidthStartsFromItsNumber) {
  const std::string base = kTuneGrid + test::kRobustAfo;
  const Study bw = load_study("t.toml", {}, base + "[tune]\nkeys = [\"filter_bandwidth\"]\nlower = [0.01]\nupper = [0.5]\n");
  const Study kc = load_study("t.toml", {}, base + "[tune]\nkeys = [\"k_c\"]\nlower = [0]\nupper = [10]\n");
  const TuneProblem pb(bw), pk(kc);
  ASSERT_EQ(pb.study_values().size(), 1u);
  EXPECT_NEAR(pb.study_values()[0], 0.0543, 1e-4);
  EXPECT_EQ(pb.score(pb.study_values()).objective, pk.score(pk.study_values()).objective);
  EXPECT_NE(pb.score({0.5}).objective, pk.score(pk.study_values()).objective);  // and the key does reach the drive
}

// The caps: a candidate over the noise gain or the bias is infeasible and
// scores 10 plus its relative excess above the area; within them it scores
// the area.
TEST(TuneProblem, ConstraintsMakeACandidateInfeasibleByTheirExcess) {
  const std::string base = kTuneGrid + test::kRobustAfo + "[tune]\nkeys = [\"k_c\"]\nlower = [0]\nupper = [10]\n";
  const TuneScore free = TuneProblem(load_study("t.toml", {}, base)).score({6.0});
  ASSERT_TRUE(free.feasible);
  EXPECT_DOUBLE_EQ(free.objective, free.area);
  ASSERT_GT(free.noise_gain, 0);
  ASSERT_GT(free.rated_bias, 0);
  const auto with = [&](const std::string& cap) { return TuneProblem(load_study("t.toml", {cap}, base)).score({6.0}); };
  const TuneScore noisy = with("tune.max_noise_gain=" + number_text(free.noise_gain / 2));
  EXPECT_FALSE(noisy.feasible);
  EXPECT_NEAR(noisy.objective, free.area + 10 + 1, 1e-9);  // twice the cap: an excess of 1
  const TuneScore biased = with("tune.max_bias=" + number_text(free.rated_bias / 4));
  EXPECT_FALSE(biased.feasible);
  EXPECT_NEAR(biased.objective, free.area + 10 + 3, 1e-9);
  const TuneScore within = with("tune.max_noise_gain=" + number_text(free.noise_gain * 2));
  EXPECT_TRUE(within.feasible);
  EXPECT_DOUBLE_EQ(within.objective, free.area);
}

// The headline objective is linearize's headline where both use one box:
// [linear.headline]'s ratios set to [uncertainty]'s half-widths (the same 8
// corners and nominal), the same scan; the two build the drives apart
// (apply_model_error there, make_instance here) and agree to the last digit.
TEST(TuneProblem, HeadlineIsLinearizesOverTheSameBox) {
  const std::string text = std::string(R"(
[grid]
speed = [0.1]
torque = [0.5]
[uncertainty]
Rs = { uniform = 0.1 }
Rr = { uniform = 0.1 }
Lm = { uniform = 0.03 }
[linear]
analysis = "closed_loop"
[linear.headline]
Rs = 0.1
Rr = 0.1
Lm = 0.03
Lsigma = 0.0
speed_step = 0.005
)") + test::kRobustAfo + "[tune]\nkeys = [\"k_c\"]\nlower = [0]\nupper = [10]\nobjective = \"headline\"\n";
  const Study st = load_study("t.toml", {}, text);
  const TuneScore s = TuneProblem(st).score({6.0});
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "s.toml", text);
  const auto r = test::run_imrobust({"linearize", (dir / "s.toml").string(), "--out", (dir / "lin").string(), "--quiet",
                                     "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream in(dir / "lin" / "manifest.json");
  const nlohmann::json h = nlohmann::json::parse(in).at("linear").at("headline").at("observers").at("afo_robust");
  ASSERT_TRUE(h.at("found").get<bool>());
  EXPECT_DOUBLE_EQ(s.headline_omega_s, h.at("min_abs_omega_s").get<double>());
  EXPECT_DOUBLE_EQ(s.objective, s.headline_omega_s);  // feasible: the objective is the headline itself
}

// The noise gain is the standard deviation of the speed estimate per unit
// current-sensor noise per phase: a simulation of the nominal drive at rated
// speed and torque with noise of 0.002 p.u. per phase, 3 s of steady state
// of 4 machines (their noise streams differ), shows it (0.627 against
// 0.631; per machine 0.60 to 0.64).
TEST(TuneProblem, NoiseGainIsTheSimulatedSpeedEstimatesSpread) {
  const std::string text = std::string("[run]\nduration = 4.0\n[mc]\nsamples = 4\n[output]\ntrace_every = 1\n") +
                           test::kRobustAfo +
                           "[tune]\nkeys = [\"k_c\"]\nlower = [0]\nupper = [10]\n";
  const Study st = load_study("tune.toml", {}, text);
  const double gain = TuneProblem(st).score({6.0}).noise_gain;
  ASSERT_GT(gain, 0);
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "s.toml", text);
  const double sigma = 0.002;
  const auto r = test::run_imrobust({"simulate", (dir / "s.toml").string(), "--speed", "1", "--torque", "0.74", "--out",
                                     (dir / "sim").string(), "--quiet", "--no-render", "--set",
                                     "sensors.noise=" + std::to_string(sigma)});
  ASSERT_EQ(r.status, 0) << r.err;
  double n = 0, sum = 0, sq = 0;
  for (const auto& row : test::read_csv(dir / "sim" / "trace.csv")) {
    if (row.at("observer") != "afo_robust" || std::stod(row.at("t")) < 1.0) continue;
    const double e = std::stod(row.at("omega_hat")) - std::stod(row.at("omega"));
    ++n, sum += e, sq += e * e;
  }
  ASSERT_GT(n, 10000);
  const double sd = std::sqrt(sq / n - (sum / n) * (sum / n));
  EXPECT_NEAR(sd / sigma, gain, 0.03 * gain) << "simulated " << sd / sigma << ", linearized " << gain;
}

// The command: tune.csv's evaluations, the manifest's best, the Monte Carlo
// check of the best against the study's values on the same samples, and
// clear refusals of a study it cannot tune.
TEST(TuneCommand, WritesEvaluationsBestAndItsMonteCarloCheck) {
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "s.toml", kTuneGrid + test::kRobustAfo +
                                       "[tune]\nkeys = [\"k_c\", \"gamma\"]\nlower = [1, 0.4]\nupper = [10, 2]\n"
                                       "starts = 2\nevaluations = 12\n");
  const auto r = test::run_imrobust({"tune", (dir / "s.toml").string(), "--out", (dir / "t").string(), "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = test::read_csv(dir / "t" / "tune.csv");
  ASSERT_FALSE(rows.empty());
  EXPECT_LE(rows.size(), 12u);
  EXPECT_EQ(rows[0].at("k_c"), "6");  // the study's values first
  EXPECT_EQ(rows[0].at("gamma"), "0.8");
  double lowest = 1e300;
  std::string best_kc;
  for (const auto& row : rows)
    if (std::stod(row.at("objective")) < lowest) lowest = std::stod(row.at("objective")), best_kc = row.at("k_c");
  std::ifstream in(dir / "t" / "manifest.json");
  const nlohmann::json m = nlohmann::json::parse(in);
  EXPECT_EQ(m.at("command"), "tune");
  EXPECT_TRUE(m.at("complete").get<bool>());
  EXPECT_DOUBLE_EQ(m.at("best").at("objective").get<double>(), lowest);
  EXPECT_EQ(test::read_file(dir / "t" / "tune.csv").find("evaluation,start,k_c,gamma,objective"), 0u);
  EXPECT_TRUE(fs::exists(dir / "t" / "tune_convergence.png"));
  // The check: both observers on the study's samples, and their comparison.
  std::set<std::string> labels;
  for (const auto& row : test::read_csv(dir / "t" / "check" / "map.csv")) labels.insert(row.at("observer"));
  EXPECT_EQ(labels, (std::set<std::string>{"afo_robust_study", "afo_robust_tuned"}));
  std::ifstream cin_(dir / "t" / "check" / "manifest.json");
  const nlohmann::json cm = nlohmann::json::parse(cin_);
  for (const auto& o : cm.at("study").at("observers"))
    if (o.at("label") == "afo_robust_tuned") {
      EXPECT_EQ(number_text(o.at("k_c").get<double>()), best_kc);
    }
  EXPECT_FALSE(test::read_csv(dir / "t" / "compare" / "compare.csv").empty());
  EXPECT_TRUE(m.contains("check")) << m.dump(1);
  // Refused: no [tune], a sweep beside it.
  test::write_file(dir / "none.toml", kTuneGrid + test::kRobustAfo);
  const auto none = test::run_imrobust({"tune", (dir / "none.toml").string(), "--out", (dir / "n").string()});
  EXPECT_EQ(none.status, 2);
  EXPECT_NE(none.err.find("no [tune] section"), std::string::npos) << none.err;
  const auto swept = test::run_imrobust({"tune", (dir / "s.toml").string(), "--out", (dir / "w").string(), "--set",
                                         "sweep={key = \"c_alpha\", values = [1, 2]}"});
  EXPECT_EQ(swept.status, 2);
  EXPECT_NE(swept.err.find("[[sweep]] and [tune] together"), std::string::npos) << swept.err;
}

// [tune]'s keys are read against the observer, with file, line and key.
TEST(TuneStudy, BadKeysAndBoundsNameTheirLine) {
  const auto reason = [](const std::string& tune) {
    try {
      load_study("t.toml", {}, std::string(test::kRobustAfo) + "[tune]\n" + tune);
    } catch (const StudyError& e) {
      return e.issues.at(0).text();
    }
    return std::string("loaded");
  };
  EXPECT_NE(reason("keys = [\"kc\"]\nlower = [0]\nupper = [1]\n").find("'kc' is not a number key of observer 'afo_robust'"),
            std::string::npos);
  EXPECT_NE(reason("keys = [\"k_f\"]\nlower = [0]\nupper = [1]\n").find("'k_f' is not a number key"), std::string::npos);
  EXPECT_NE(reason("keys = [\"k_c\"]\nlower = [-1]\nupper = [1]\n").find("t.toml:10:10: key 'tune.lower': k_c: must be >= 0"),
            std::string::npos)
      << reason("keys = [\"k_c\"]\nlower = [-1]\nupper = [1]\n");
  EXPECT_NE(reason("keys = [\"k_c\"]\nlower = [2]\nupper = [1]\n").find("must be above its lower bound 2"), std::string::npos);
  EXPECT_NE(reason("keys = [\"k_c\", \"gamma\"]\nlower = [2]\nupper = [3, 4]\n").find("expected a list of 2 numbers"),
            std::string::npos);
  EXPECT_NE(reason("observer = \"x\"\nkeys = [\"k_c\"]\nlower = [0]\nupper = [1]\n").find("no observer labelled 'x'"),
            std::string::npos);
}

}  // namespace
}  // namespace imr::engine
