// The Monte Carlo tolerance (engine/mc_tolerance.h): each limit is checked
// by imrobust run itself, a study whose error is fixed at the deviation
// found (run's draws, make_instance and map: nothing of the search shared),
// and against the linear limit where the drive's equilibrium is lost.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "cli_support.h"
#include "test_studies.h"
#include "engine/map.h"
#include "engine/mc_tolerance.h"
#include "engine/samples.h"
#include "engine/study.h"
#include "engine/tolerance.h"
#include "kernels/linear.h"

namespace imr::engine {
namespace {

namespace fs = std::filesystem;
using imr::test::read_csv;
using imr::test::run_imrobust;
using imr::test::scratch_dir;
using imr::test::write_file;

const char* const kObserver = imr::test::kRobustAfo;

// The robust AFO at 0.05 p.u. regenerating, where a model Rs a few per cent
// low loses the drive (the linear limit is a fold at -6.9 %).
std::string study_text(const std::string& uncertainty, const std::string& extra, int samples = 12) {
  return "[grid]\nspeed = [0.05]\ntorque = [-0.75]\n[mc]\nsamples = " + std::to_string(samples) +
         "\nseed = 4\n[run]\nduration = 2.0\n[uncertainty]\n" + uncertainty + extra + kObserver;
}

const std::string kErrors = "Rs = { uniform = 0.1 }\nLm = { uniform = 0.1 }\n";

Study load(const std::string& text) { return load_study("t.toml", {}, text); }

McCellTolerance tolerance_of(const Study& st) {
  const std::vector<Cell> cells = make_cells(st);
  const std::optional<McCellTolerance> t =
      mc_tolerance(st, cells[0], 0, st.observers[0], tolerance_errors(st), draw_samples(st), nullptr);
  EXPECT_TRUE(t.has_value());
  return *t;
}

// imrobust run's p_unstable of the study with `uncertainty` (the same seed
// and samples): a number of a map row.
double run_p(const fs::path& dir, const std::string& name, const std::string& uncertainty) {
  write_file(dir / (name + ".toml"), study_text(uncertainty, ""));
  const auto r = run_imrobust({"run", (dir / (name + ".toml")).string(), "--out", (dir / name).string(), "--quiet",
                               "--no-render"});
  EXPECT_EQ(r.status, 0) << r.err;
  const auto rows = read_csv(dir / name / "map.csv");
  EXPECT_EQ(rows.size(), 1u);
  return rows.empty() ? -1 : std::stod(rows[0].at("p_unstable"));
}

std::string exact(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

// With the other errors sampled, the tolerated deviation and the nearest one
// beyond it are the p_unstable of run with the error fixed there and the
// others drawn as in the study: at most the level, and above it.
TEST(McTolerance, EachLimitIsRunsVerdictWithTheErrorFixedThere) {
  const fs::path dir = scratch_dir();
  const std::string tol = "[tolerance]\nerrors = [\"Rs\"]\nothers = \"sampled\"\nlevel = 0.25\nsteps = 5\naccuracy = 0.05\n";
  const Study st = load(study_text(kErrors, tol));
  const McCellTolerance t = tolerance_of(st);
  ASSERT_EQ(t.samples, 12);
  const McLimit& lo = t.errors[0][0];
  ASSERT_EQ(lo.kind, McLimitKind::unstable) << mc_limit_name(lo.kind);
  EXPECT_LE(lo.limit.unstable, 3);
  EXPECT_GT(lo.beyond.unstable, 3);
  EXPECT_LE(std::fabs(lo.beyond.x - lo.limit.x), 0.05 * 0.1 + 1e-15);
  EXPECT_LT(lo.beyond.x, lo.limit.x);
  EXPECT_NEAR(run_p(dir, "at_limit", "Rs = { fixed = " + exact(1 + lo.limit.x) + " }\nLm = { uniform = 0.1 }\n"),
              lo.limit.unstable / 12.0, 1e-12);
  EXPECT_NEAR(run_p(dir, "beyond", "Rs = { fixed = " + exact(1 + lo.beyond.x) + " }\nLm = { uniform = 0.1 }\n"),
              lo.beyond.unstable / 12.0, 1e-12);
  // The box at its tolerated scale: every spread times the scale.
  ASSERT_NE(t.box.kind, McLimitKind::nominal);
  const double s = t.box.limit.x;
  EXPECT_NEAR(run_p(dir, "box", "Rs = { uniform = " + exact(0.1 * s) + " }\nLm = { uniform = " + exact(0.1 * s) + " }\n"),
              t.box.limit.unstable / 12.0, 1e-12);
  if (t.box.kind == McLimitKind::unstable) {
    EXPECT_NEAR(run_p(dir, "box_beyond", "Rs = { uniform = " + exact(0.1 * t.box.beyond.x) +
                                             " }\nLm = { uniform = " + exact(0.1 * t.box.beyond.x) + " }\n"),
                t.box.beyond.unstable / 12.0, 1e-12);
  }
}

// The others nominal and no noise: one drive per deviation, and a limit is
// the first step outward not tolerated; every step before it holds in run.
TEST(McTolerance, TheLimitIsTheFirstExitFromNominal) {
  const fs::path dir = scratch_dir();
  const std::string tol = "[tolerance]\nerrors = [\"Rs\"]\nsteps = 10\naccuracy = 0.02\nbox = false\n";
  const Study st = load(study_text(kErrors, tol));
  const McCellTolerance t = tolerance_of(st);
  ASSERT_EQ(t.samples, 1);
  const McLimit& lo = t.errors[0][0];
  ASSERT_EQ(lo.kind, McLimitKind::unstable);
  EXPECT_EQ(lo.limit.unstable, 0);
  EXPECT_EQ(lo.beyond.unstable, 1);
  // Every step of 0.05 from nominal to the limit, and the limit, as a list
  // of model Rs: one sample each, all held; the nearest beyond is lost.
  std::string list;
  int held = 0;
  for (double e = 0; e > lo.limit.x; e -= 0.05, ++held) list += exact(1 + e) + ", ";
  list += exact(1 + lo.limit.x) + ", " + exact(1 + lo.beyond.x);
  write_file(dir / "steps.toml", study_text("Rs = { list = [" + list + "] }\n", "", held + 2));
  const auto r = run_imrobust({"run", (dir / "steps.toml").string(), "--out", (dir / "steps").string(), "--quiet",
                               "--no-render", "--set", "output.instances=true"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = read_csv(dir / "steps" / "instances.csv");
  int k = 0;
  for (const auto& row : rows) {
    if (row.at("observer") != "afo_robust") continue;
    const bool unstable = row.at("outcome") == "diverged" || row.at("outcome") == "oscillating" ||
                          row.at("outcome") == "limit";
    EXPECT_EQ(unstable, k == held + 1) << "sample " << k << ": " << row.at("outcome");
    ++k;
  }
  EXPECT_EQ(k, held + 2);
}

// Where the linearized drive loses its equilibrium (a fold), the simulated
// drive is lost there too: at two cells the two limits are one bisection
// step apart at most, with the same steps and accuracy (the classical AFO
// at 0.2 p.u. regenerating and the robust AFO at 0.01 p.u. motoring, the
// model's Rs low). Where the linear limit is max Re(s) crossing zero they
// need not agree: studies/README.md, "Tolerance", says where and why.
TEST(McTolerance, AgreesWithTheLinearFoldToOneBisectionStep) {
  struct Case {
    double speed, torque;
    const char* observer;
  };
  const std::string both = std::string(kObserver) + "[[observers]]\nlabel = \"afo_classical\"\nkind = \"afo\"\nk_c = 0.0\n";
  for (const Case& c : {Case{0.2, -0.75, "afo_classical"}, Case{0.01, 0.25, "afo_robust"}}) {
    const std::string text = "[grid]\nspeed = [" + exact(c.speed) + "]\ntorque = [" + exact(c.torque) +
                             "]\n[run]\nduration = 10.0\n[uncertainty]\nRs = { uniform = 0.1 }\n"
                             "[tolerance]\naccuracy = 0.01\nbox = false\n" + both;
    const Study st = load(text);
    const std::size_t o = std::string(c.observer) == "afo_robust" ? 0 : 1;
    const std::vector<Cell> cells = make_cells(st);
    const std::vector<ToleranceError> errors = tolerance_errors(st);
    const CellTolerance lin = linear_tolerance(st, cells[0], 0, st.observers[o], block_config(st, st.observers[o]), errors);
    const std::optional<McCellTolerance> mc =
        mc_tolerance(st, cells[0], 0, st.observers[o], errors, draw_samples(st), nullptr);
    ASSERT_TRUE(mc.has_value());
    const StabilityLimit& l = lin.limits[0][0];
    const McLimit& m = mc->errors[0][0];
    ASSERT_EQ(l.kind, LimitKind::no_equilibrium) << c.observer;
    ASSERT_EQ(m.kind, McLimitKind::unstable) << c.observer;
    const double step = 0.01 * 0.1;
    EXPECT_LE(std::fabs(m.limit.x - l.stable), step + 1e-12) << c.observer << ": linear " << l.stable << ", simulated "
                                                             << m.limit.x;
  }
}

// Why the simulated limit can lie well inside the linear one where max
// Re(s) crosses zero: the classical AFO at 0.15 p.u., T = -0.35, its model
// Rs 35 % low, is linearly stable (the limit is -38.75 %), and its
// equilibrium attracts what starts near it under the drive's own period map
// (kernels/linear.h map_value, one control period of the kernel in the
// frame turning at omega_s); but a run starts at the nominal drive's steady
// state, outside that basin: from there the same map settles in another
// steady state, the speed estimate 0.14 p.u. off, where the estimation error
// exceeds run's divergence threshold (the simulated limit is -29 %).
TEST(McTolerance, AStableEquilibriumWhoseBasinMissesTheRunsStart) {
  const Study st = load("[grid]\nspeed = [0.15]\ntorque = [-0.35]\n[uncertainty]\nRs = { uniform = 0.1 }\n"
                        "[tolerance]\n[[observers]]\nlabel = \"afo_classical\"\nkind = \"afo\"\nk_c = 0.0\n");
  const Cell cell = make_cells(st)[0];
  const InstanceSpec spec = tolerance_instance(st, cell, 0, st.observers[0], Quantity::Rs, -0.35);
  const DriveConfig cfg = block_config(st, st.observers[0]);
  const OperatingPoint op{cell.omega, cell.torque};
  const LinearResult r = linearize(spec, cfg, op, tolerance_options(st));
  ASSERT_EQ(r.cls, LinearClass::stable);
  const CellMap m = make_cell_map(spec, cfg, op, Analysis::closed_loop);
  int k_hat = -1;
  for (int k = 0; k < m.lay.n; ++k)
    if (m.lay.elem[k] == lin_detail::kObsOmega) k_hat = k;
  ASSERT_GE(k_hat, 0);
  // The speed estimate's error after `seconds` of the map from z.
  const auto error_after = [&](VecX z, double seconds) {
    const long periods = std::lround(seconds * st.omega_base / cfg.Ts);
    for (long k = 0; k < periods && std::isfinite(z[k_hat]); ++k) z = map_value(m, z, r.omega_s);
    return std::fabs(z[k_hat] - op.speed);
  };
  const double bias = std::fabs(r.speed_bias);
  // A tenth of the way from the equilibrium to the run's start: back to it.
  const VecX near = r.fixed_point + 0.1 * (m.z0 - r.fixed_point);
  EXPECT_NEAR(error_after(near, 5.0), bias, 1e-6);
  // From the run's start (the nominal steady state, the estimate exact):
  // another steady state.
  const double e5 = error_after(m.z0, 5.0);
  EXPECT_GT(e5, bias + 0.1);
  EXPECT_NEAR(error_after(m.z0, 10.0), e5, 1e-6);
  // And the run agrees: its drive at this error diverges.
  const McCellTolerance t = tolerance_of(load("[grid]\nspeed = [0.15]\ntorque = [-0.35]\n[uncertainty]\n"
                                              "Rs = { uniform = 0.1 }\n[tolerance]\nbox = false\n[[observers]]\n"
                                              "label = \"afo_classical\"\nkind = \"afo\"\nk_c = 0.0\n"));
  EXPECT_EQ(t.errors[0][0].kind, McLimitKind::unstable);
  EXPECT_GT(t.errors[0][0].limit.x, -0.35);
}

}  // namespace
}  // namespace imr::engine
