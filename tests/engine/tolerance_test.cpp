// The linear tolerance ([tolerance], engine/tolerance.h, kernels/linear_path.h):
// the slope of max Re(s) against central differences of re-solved
// equilibria, each limit against a dense scan of full linearizations
// (linearize from the exact start, no continuation shared), and the
// command's tolerance.csv and its errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "cli_support.h"
#include "test_studies.h"
#include "engine/linear_scans.h"
#include "engine/samples.h"
#include "engine/study.h"
#include "engine/tolerance.h"

namespace imr::engine {
namespace {

const std::string kStudy = std::string(R"(
[grid]
speed = [0.05, 0.3]
torque = [-0.74]
[uncertainty]
Rs = { uniform = 0.1 }
Rr = { uniform = 0.1 }
Lm = { uniform = 0.03 }
temperature = { uniform = 20.0 }
[tolerance]
)") + test::kRobustAfo + R"(
[[observers]]
label = "afo_classical"
kind = "afo"
k_c = 0.0
)";

Study study(const std::vector<std::string>& sets = {}) { return load_study("t.toml", sets, std::string(kStudy)); }

std::size_t error_index(const std::vector<ToleranceError>& errors, Quantity q) {
  for (std::size_t k = 0; k < errors.size(); ++k)
    if (errors[k].q == q) return k;
  throw std::logic_error("no such error");
}

double max_real_at(const Study& st, const Cell& c, Quantity q, double e) {
  const DriveConfig cfg = block_config(st, st.observers[0]);
  return linearize(tolerance_instance(st, c, 0, st.observers[0], q, e), cfg, {c.omega, c.torque}, tolerance_options(st))
      .max_real;
}

TEST(Tolerance, SlopeEqualsCentralDifferencesOfSolvedEquilibria) {
  const Study st = study();
  const DriveConfig cfg = block_config(st, st.observers[0]);
  for (const Cell& c : make_cells(st))
    for (Quantity q : {Quantity::Rs, Quantity::Rr, Quantity::Lm, Quantity::temperature}) {
      const double d = q == Quantity::temperature ? 0.05 : 1e-4;
      const LinearResult r =
          linearize(tolerance_instance(st, c, 0, st.observers[0], q, 0.0), cfg, {c.omega, c.torque}, tolerance_options(st));
      const auto spec_at = [&](double e) { return tolerance_instance(st, c, 0, st.observers[0], q, e); };
      const double slope = max_real_slope(spec_at, 0.0, d * 1e-2, cfg, {c.omega, c.torque}, tolerance_options(st), r);
      const double fd = (max_real_at(st, c, q, d) - max_real_at(st, c, q, -d)) / (2 * d);
      EXPECT_NEAR(slope, fd, 1e-3 * std::fabs(fd) + 1e-9)
          << quantity_key(q) << " at (" << c.omega << ", " << c.torque << ")";
    }
}

// Each limit against full linearizations (exact start, then the model
// ramped from the plant's: nothing of the continuation shared) on a grid of
// a hundredth of the half-width: stable on the grid up to the limit, not
// stable from the first value it names not stable on. Both ways a limit
// ends: a fold of the closed loop (the robust AFO at 0.05, T = -0.74, where
// the model's Rs may be at most about 7 % low) and max Re(s) crossing zero
// (the classical AFO's estimator just outside its band, 0.17).
struct LimitCase {
  const char* name;
  const char* analysis;
  std::size_t observer;
  double speed;
  Quantity q;
  int side;  // 0: below nominal, 1: above
  LimitKind kind;
};
void PrintTo(const LimitCase& c, std::ostream* os) { *os << c.name; }
class ToleranceLimit : public ::testing::TestWithParam<LimitCase> {};

TEST_P(ToleranceLimit, AgreesWithADenseScanOfFullLinearizations) {
  const LimitCase& lc = GetParam();
  const Study st = study({std::string("tolerance.analysis=\"") + lc.analysis + "\"",
                          "grid.speed=[" + std::to_string(lc.speed) + "]"});
  const Cell c = make_cells(st)[0];
  const ObserverChoice& obs = st.observers[lc.observer];
  const DriveConfig cfg = block_config(st, obs);
  const std::vector<ToleranceError> errors = tolerance_errors(st);
  const std::size_t k = error_index(errors, lc.q);
  const CellTolerance t = linear_tolerance(st, c, 0, obs, cfg, errors);
  const StabilityLimit& lim = t.limits[k][std::size_t(lc.side)];
  ASSERT_EQ(t.nominal.cls, LinearClass::stable);
  EXPECT_EQ(lim.kind, lc.kind) << limit_kind_name(lim.kind);
  const double hw = errors[k].half_width, sign = lc.side == 0 ? -1 : 1;
  EXPECT_GT(sign * lim.stable, 0);
  EXPECT_LE(std::fabs(lim.beyond - lim.stable), st.tolerance.accuracy * hw * (1 + 1e-9));
  const double grid = hw / 100;
  int checked_stable = 0, checked_beyond = 0;
  for (int j = 1; j * grid <= 1.3 * std::fabs(lim.beyond); ++j) {
    const double e = sign * j * grid;
    const LinearClass cls =
        linearize(tolerance_instance(st, c, 0, obs, lc.q, e), cfg, {c.omega, c.torque}, tolerance_options(st)).cls;
    if (std::fabs(e) <= std::fabs(lim.stable)) {
      EXPECT_EQ(cls, LinearClass::stable) << "e = " << e << " inside the limit " << lim.stable;
      ++checked_stable;
    } else if (std::fabs(e) >= std::fabs(lim.beyond)) {
      EXPECT_NE(cls, LinearClass::stable) << "e = " << e << " beyond the limit " << lim.beyond;
      ++checked_beyond;
    }
  }
  EXPECT_GE(checked_stable, 3);
  EXPECT_GE(checked_beyond, 3);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ToleranceLimit,
    ::testing::Values(
        LimitCase{"robust_afo_rs_low_fold", "closed_loop", 0, 0.05, Quantity::Rs, 0, LimitKind::no_equilibrium},
        LimitCase{"robust_afo_temperature_cold_fold", "closed_loop", 0, 0.05, Quantity::temperature, 0,
                  LimitKind::no_equilibrium},
        LimitCase{"classical_afo_rs_low_crossing", "estimator", 1, 0.17, Quantity::Rs, 0, LimitKind::unstable},
        LimitCase{"classical_afo_lm_high_crossing", "estimator", 1, 0.17, Quantity::Lm, 1, LimitKind::unstable},
        LimitCase{"classical_afo_closed_loop_lm_high_fold", "closed_loop", 1, 0.2, Quantity::Lm, 1,
                  LimitKind::no_equilibrium}),
    [](const auto& info) { return std::string(info.param.name); });

// Stable to the end searched: `reach`, with the end as the stable value
// and nothing beyond; not stable at nominal: `nominal`, no values.
TEST(Tolerance, ReachAndNominalLimits) {
  const Study st = study();
  const std::vector<ToleranceError> errors = tolerance_errors(st);
  const Cell c = make_cells(st)[1];  // 0.3 p.u.: the robust AFO holds every error to 5 half-widths
  const CellTolerance t = linear_tolerance(st, c, 1, st.observers[0], block_config(st, st.observers[0]), errors);
  for (std::size_t k = 0; k < errors.size(); ++k) {
    EXPECT_EQ(t.limits[k][0].kind, LimitKind::reach);
    EXPECT_EQ(t.limits[k][0].stable, errors[k].lower_end);
    EXPECT_EQ(t.limits[k][1].stable, errors[k].upper_end);
    EXPECT_TRUE(std::isnan(t.limits[k][1].beyond));
  }
  EXPECT_DOUBLE_EQ(errors[0].upper_end, 0.5);  // Rs: 5 x 0.1
  EXPECT_DOUBLE_EQ(errors[3].lower_end, -100);  // temperature: 5 x 20 K
  const Study cl = study({"grid.speed=[0.05]"});
  const CellTolerance u = linear_tolerance(cl, make_cells(cl)[0], 0, cl.observers[1], block_config(cl, cl.observers[1]), errors);
  EXPECT_NE(u.nominal.cls, LinearClass::stable);  // inside the classical AFO's band
  for (const auto& lim : u.limits) EXPECT_EQ(lim[0].kind, LimitKind::nominal);
}


// A plant-side error is the plant's, and with uncertainty.step_at (which
// steps it in during a run) the linearized drive has it all the same.
TEST(Tolerance, PlantSideErrorsAndTheirStepAreTheSameDrive) {
  const Study plant = study({"uncertainty.side=\"plant\"", "grid.speed=[0.05]"});
  const Study stepped = study({"uncertainty.side=\"plant\"", "uncertainty.step_at=0.5", "grid.speed=[0.05]"});
  const std::vector<ToleranceError> errors = tolerance_errors(plant);
  const auto limits = [&](const Study& st) {
    return linear_tolerance(st, make_cells(st)[0], 0, st.observers[0], block_config(st, st.observers[0]), errors);
  };
  const CellTolerance a = limits(plant), b = limits(stepped);
  const CellTolerance m = limits(study({"grid.speed=[0.05]"}));
  for (std::size_t k = 0; k < errors.size(); ++k)
    for (int side = 0; side < 2; ++side) {
      EXPECT_EQ(a.limits[k][std::size_t(side)].stable, b.limits[k][std::size_t(side)].stable) << k << " " << side;
      EXPECT_EQ(a.limits[k][std::size_t(side)].kind, b.limits[k][std::size_t(side)].kind) << k << " " << side;
    }
  // The plant's Rs 7 % high is not the model's 7 % low (the drive's own
  // operating point moves with its plant): a different limit, but a limit.
  EXPECT_EQ(m.limits[0][0].kind, LimitKind::no_equilibrium);
  EXPECT_NE(a.limits[0][0].stable, m.limits[0][0].stable);
  bool some_limit = false;  // so the stepped drive's equal limits are not all `reach` by default
  for (const auto& l : a.limits) some_limit = some_limit || l[0].kind != LimitKind::reach || l[1].kind != LimitKind::reach;
  EXPECT_TRUE(some_limit);
}

// The curve's points against the linearize headline's scan
// (engine/linear_scans.h: its own model-error path, apply_model_error) with
// the one model error as its tolerance set: the same lowest stable speed
// and |omega_s|, at three Rs errors and both analyses.
TEST(ToleranceCurve, EqualsTheHeadlineScanWithThatOneModelError) {
  for (const char* analysis : {"closed_loop", "estimator"}) {
    const Study st = study({std::string("tolerance.analysis=\"") + analysis + "\""});
    const ObserverChoice& obs = st.observers[0];
    const DriveConfig cfg = block_config(st, obs);
    std::vector<double> speeds;
    for (int k = 0; k <= 40; ++k) speeds.push_back(0.3 - 0.01 * k);
    InstanceSpec spec = base_instance(st);
    spec.observer = obs.observer;
    spec.observer_keys = obs.keys;
    spec.p.sensored = 0;
    for (double e : {-0.1, 0.0, 0.2}) {
      const Headline c = min_stable_omega_s(st, obs, cfg, Quantity::Rs, e, -0.74, speeds);
      ModelError m;
      m.Rs = 1 + e;
      const Headline h = headline_min_omega_s(spec, cfg, -0.74, speeds, {m}, tolerance_options(st));
      EXPECT_EQ(c.found, h.found) << analysis << " " << e;
      EXPECT_DOUBLE_EQ(c.speed, h.speed) << analysis << " " << e;
      EXPECT_NEAR(c.omega_s, h.omega_s, 1e-12) << analysis << " " << e;
      EXPECT_DOUBLE_EQ(c.first_failure, h.first_failure) << analysis << " " << e;
      EXPECT_EQ(c.failure, h.failure) << analysis << " " << e;
      EXPECT_GT(c.speed, 0) << analysis << " " << e;  // regeneration holds down to some positive speed
    }
  }
}

// imrobust tolerance through the command line: one row per (observer,
// cell, error) in map order; the same bytes for any thread count, after a
// resume of an interrupted run (here: with half the records taken away)
// and from merged shards; the manifest says what was searched.
TEST(ToleranceCommand, SameFilesOverThreadsResumeAndShards) {
  namespace fs = std::filesystem;
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "t.toml", std::string("[study]\nname = \"tol\"\n") + kStudy);
  const std::string study = (dir / "t.toml").string();
  const auto tol = [&](std::vector<std::string> args) {
    // A curve of two deviations each way on a coarser scan: the files, not the numbers, are compared.
    args.insert(args.begin(), {"tolerance", study, "--quiet", "--no-render", "--set", "tolerance.curve_steps=2",
                               "--set", "linear.headline.speed_step=0.01"});
    return test::run_imrobust(args);
  };
  ASSERT_EQ(tol({"--out", (dir / "one").string(), "--threads", "1"}).status, 0);
  ASSERT_EQ(tol({"--out", (dir / "two").string(), "--threads", "2"}).status, 0);
  const std::string csv = test::read_file(dir / "one" / "tolerance.csv");
  EXPECT_EQ(csv, test::read_file(dir / "two" / "tolerance.csv"));
  const std::vector<test::CsvRow> rows = test::read_csv(dir / "one" / "tolerance.csv");
  ASSERT_EQ(rows.size(), 2u * 2u * 4u);  // observers x cells x errors
  // The curve: observers x errors x (2 x 2 + 1) deviations, 0 in the middle.
  const std::vector<test::CsvRow> curve = test::read_csv(dir / "one" / "tolerance_curve.csv");
  ASSERT_EQ(curve.size(), 2u * 4u * 5u);
  EXPECT_EQ(curve[0].at("deviation"), "-0.5");
  EXPECT_EQ(curve[1].at("deviation"), "-0.25");
  EXPECT_EQ(curve[2].at("deviation"), "0");
  EXPECT_EQ(test::read_file(dir / "one" / "tolerance_curve.csv"), test::read_file(dir / "two" / "tolerance_curve.csv"));
  EXPECT_EQ(rows[0].at("observer"), "afo_robust");
  EXPECT_EQ(rows[0].at("speed"), "0.05");
  EXPECT_EQ(rows[0].at("error"), "Rs");
  EXPECT_EQ(rows[0].at("lower_limit"), "no_equilibrium");
  EXPECT_EQ(rows[3].at("error"), "temperature");
  EXPECT_EQ(rows[3].at("unit"), "K");
  const nlohmann::json m = nlohmann::json::parse(test::read_file(dir / "one" / "manifest.json"));
  EXPECT_EQ(m.at("command"), "tolerance");
  EXPECT_EQ(m.at("tolerance").at("analysis"), "closed_loop");
  EXPECT_EQ(m.at("tolerance").at("errors").size(), 4u);
  EXPECT_EQ(m.at("tolerance").at("errors")[3].at("lower_end"), -100.0);
  EXPECT_TRUE(m.at("complete").get<bool>());

  // Half the records gone: --resume computes the rest, the same bytes.
  test::keep_records(dir / "two" / "tolerance.jsonl", 2);
  fs::remove(dir / "two" / "tolerance.csv");
  ASSERT_EQ(tol({"--out", (dir / "two").string(), "--resume"}).status, 0);
  EXPECT_EQ(csv, test::read_file(dir / "two" / "tolerance.csv"));

  for (const char* k : {"1", "2"})
    ASSERT_EQ(tol({"--out", (dir / (std::string("s") + k)).string(), "--shard", std::string(k) + "/2"}).status, 0);
  const auto merged = test::run_imrobust({"merge", (dir / "s1").string(), (dir / "s2").string(), "--out",
                                          (dir / "merged").string(), "--quiet", "--no-render"});
  ASSERT_EQ(merged.status, 0) << merged.err;
  EXPECT_EQ(csv, test::read_file(dir / "merged" / "tolerance.csv"));
  EXPECT_EQ(test::read_file(dir / "one" / "tolerance_curve.csv"), test::read_file(dir / "merged" / "tolerance_curve.csv"));
}

// The Monte Carlo tolerance and the Sobol indices through the command
// line: tolerance_mc.csv and sensitivity.csv are the same bytes for one or
// two threads, one lane or the default width, and after a resume with
// records taken away; a sensor error, which has no linear limit, has a
// simulated one, and no growth-rate indices.
TEST(ToleranceCommand, MonteCarloSameFilesOverThreadsLanesAndResume) {
  namespace fs = std::filesystem;
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "t.toml",
                   "[study]\nname = \"tolmc\"\n[grid]\nspeed = [0.05, 0.3]\ntorque = [-0.74]\n[mc]\nsamples = 6\n"
                   "[run]\nduration = 1.0\n[uncertainty]\nRs = { uniform = 0.1 }\nsensors.offset_a = { uniform = 0.01 }\n"
                   "[tolerance]\nmonte_carlo = true\nothers = \"sampled\"\nsteps = 4\naccuracy = 0.05\ncurve_steps = 0\n"
                   "sobol_samples = 16\nbootstrap = 50\n"
                   "[[observers]]\nlabel = \"afo_robust\"\nkind = \"afo\"\nk_c = 6.0\nk_f = \"sign_hat\"\n");
  const auto tol = [&](const std::string& out, std::vector<std::string> args) {
    args.insert(args.begin(), {"tolerance", (dir / "t.toml").string(), "--quiet", "--no-render", "--out", (dir / out).string()});
    return test::run_imrobust(args);
  };
  ASSERT_EQ(tol("one", {"--threads", "1"}).status, 0);
  ASSERT_EQ(tol("two", {"--threads", "2"}).status, 0);
  ASSERT_EQ(tol("lane", {"--set", "run.lanes=1"}).status, 0);
  const std::string csv = test::read_file(dir / "one" / "tolerance_mc.csv");
  EXPECT_EQ(csv, test::read_file(dir / "two" / "tolerance_mc.csv"));
  EXPECT_EQ(csv, test::read_file(dir / "lane" / "tolerance_mc.csv"));
  const std::string sens = test::read_file(dir / "one" / "sensitivity.csv");
  EXPECT_EQ(sens, test::read_file(dir / "two" / "sensitivity.csv"));
  EXPECT_EQ(sens, test::read_file(dir / "lane" / "sensitivity.csv"));
  const std::vector<test::CsvRow> sobol = test::read_csv(dir / "one" / "sensitivity.csv");
  ASSERT_EQ(sobol.size(), 2u * 2u * 2u);  // cells x outputs x inputs
  EXPECT_EQ(sobol[2].at("output"), "growth");
  EXPECT_EQ(sobol[2].at("absent"), "not_linearizable");
  const std::vector<test::CsvRow> rows = test::read_csv(dir / "one" / "tolerance_mc.csv");
  ASSERT_EQ(rows.size(), 2u * 3u);  // cells x (errors + box)
  EXPECT_EQ(rows[1].at("error"), "sensors.offset_a");
  EXPECT_EQ(rows[1].at("samples"), "6");
  EXPECT_NE(rows[1].at("upper_limit"), "");
  EXPECT_NE(rows[1].at("upper"), "");
  EXPECT_EQ(rows[2].at("error"), "box");
  EXPECT_EQ(rows[2].at("lower_limit"), "");
  const nlohmann::json m = nlohmann::json::parse(test::read_file(dir / "one" / "manifest.json"));
  EXPECT_EQ(m.at("tolerance").at("monte_carlo").at("others"), "sampled");
  test::keep_records(dir / "two" / "tolerance.jsonl", 3);  // of six
  ASSERT_EQ(tol("two", {"--resume"}).status, 0);
  EXPECT_EQ(csv, test::read_file(dir / "two" / "tolerance_mc.csv"));
  EXPECT_EQ(sens, test::read_file(dir / "two" / "sensitivity.csv"));
}

// render reads what tolerance wrote: a damaged sensitivity.csv or
// tolerance_mc.csv is bad input with its file and line, never a crash.
TEST(ToleranceCommand, RenderRefusesDamagedToleranceFiles) {
  namespace fs = std::filesystem;
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "t.toml", "[grid]\nspeed = [0.05, 0.3]\ntorque = [-0.74]\n[mc]\nsamples = 2\n[run]\nduration = 0.2\n"
                                   "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\nmonte_carlo = true\nsteps = 2\n"
                                   "accuracy = 0.1\nsobol_samples = 4\nbootstrap = 5\ncurve_steps = 0\n");
  const fs::path out = dir / "o";
  ASSERT_EQ(test::run_imrobust({"tolerance", (dir / "t.toml").string(), "--out", out.string(), "--quiet", "--no-render"}).status, 0);
  ASSERT_EQ(test::run_imrobust({"render", out.string()}).status, 0);
  for (const char* file : {"sensitivity.csv", "tolerance_mc.csv"}) {
    const std::string good = test::read_file(out / file);
    const std::size_t second = good.find('\n') + 1;
    test::write_file(out / file, good.substr(0, second) + "x" + good.substr(good.find(',', second)));
    const auto r = test::run_imrobust({"render", out.string()});
    EXPECT_EQ(r.status, 2) << file << ": " << r.err;
    EXPECT_NE(r.err.find(std::string(file) + ":2: speed = 'x'"), std::string::npos) << r.err;
    test::write_file(out / file, good);
  }
}

// A study without uncertain quantities has nothing to search: refused
// with exit 2, naming the file. Inverter and sensor errors are listed as
// not linearizable (they break rotational invariance), with their ends.
TEST(ToleranceCommand, NothingToSearchIsRefusedAndInverterErrorsAreNotLinearizable) {
  namespace fs = std::filesystem;
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "none.toml", "[grid]\nspeed = [0.3]\ntorque = [0.5]\n");
  const auto r = test::run_imrobust({"tolerance", (dir / "none.toml").string(), "--out", (dir / "o").string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find((dir / "none.toml").string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("[uncertainty]"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "o" / "tolerance.csv"));
  test::write_file(dir / "inv.toml",
                   "[grid]\nspeed = [0.3]\ntorque = [0.5]\n"
                   "[uncertainty]\nRs = { uniform = 0.1 }\nsensors.offset_a = { uniform = 0.01 }\n");
  ASSERT_EQ(test::run_imrobust({"tolerance", (dir / "inv.toml").string(), "--out", (dir / "i").string(), "--quiet",
                                "--no-render"})
                .status,
            0);
  const std::vector<test::CsvRow> rows = test::read_csv(dir / "i" / "tolerance.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].at("upper_limit"), "reach");
  EXPECT_EQ(rows[1].at("error"), "sensors.offset_a");
  EXPECT_EQ(rows[1].at("unit"), "p.u.");
  EXPECT_EQ(rows[1].at("lower_limit"), "not_linearizable");
  EXPECT_EQ(rows[1].at("upper_limit"), "not_linearizable");
  EXPECT_EQ(rows[1].at("lower"), "");
  EXPECT_EQ(rows[1].at("lower_end"), "-0.05");  // 5 half-widths each way
  EXPECT_EQ(rows[1].at("upper_end"), "0.05");
  EXPECT_EQ(nlohmann::json::parse(test::read_file(dir / "i" / "manifest.json")).at("tolerance").at("linearization_obstacle"), "");
  // A nominal drive without an equilibrium (sensor noise, an offset) is named as such.
  const auto noisy = test::run_imrobust({"tolerance", (dir / "inv.toml").string(), "--out", (dir / "n").string(),
                                         "--no-render", "--set", "sensors.noise=0.002", "--set", "sensors.offset_b=0.01"});
  ASSERT_EQ(noisy.status, 0) << noisy.err;
  EXPECT_NE(noisy.err.find("has current-sensor offsets and sensor noise, which break rotational invariance"),
            std::string::npos) << noisy.err;
  EXPECT_EQ(test::read_csv(dir / "n" / "tolerance.csv")[0].at("lower_limit"), "nominal");
}

}  // namespace
}  // namespace imr::engine
