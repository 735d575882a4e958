// imrobust linearize, end to end through the command line: the classical
// AFO's linear map, determinism across thread counts, a bad study refused,
// and agreement with the nonlinear Monte Carlo (imrobust run) where the
// linear map is clear.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "cli_support.h"

namespace {

namespace fs = std::filesystem;
using imr::test::read_file;
using imr::test::run_imrobust;
using imr::test::scratch_dir;
using imr::test::write_file;

struct Rows {
  std::vector<std::string> cols;
  std::vector<std::vector<std::string>> rows;
  int col(const std::string& n) const {
    for (std::size_t k = 0; k < cols.size(); ++k)
      if (cols[k] == n) return int(k);
    return -1;
  }
};
Rows parse_csv(const std::string& text) {
  Rows r;
  std::istringstream in(text);
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> v;
    std::istringstream ls(line);
    std::string c;
    while (std::getline(ls, c, ',')) v.push_back(c);
    if (first) r.cols = v, first = false;
    else r.rows.push_back(v);
  }
  return r;
}

// The classical AFO (Table II gains, k_c = 0) around the omega_s = 0 line of
// T = -+0.75 (omega = +-0.024): just inside and just outside it.
const char* kMapStudy = R"(
[study]
name = "lin"
[grid]
speed = [-0.3, -0.1, -0.03, -0.02, 0.02, 0.03, 0.1, 0.3]
torque = [-0.75, 0.75]
[run]
duration = 2.0
[[observers]]
label = "classical"
k_c = 0.0
)";

TEST(Linearize, ClassicalAfoUnstableOnlyInLowSpeedRegenerationInsideTheZeroSynchronousLine) {
  const fs::path dir = scratch_dir();
  write_file(dir / "study.toml", kMapStudy);
  const auto r = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / "o").string(), "--quiet",
                               "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  const Rows t = parse_csv(read_file(dir / "o" / "linear_map.csv"));
  for (const char* c : {"speed", "torque", "max_real", "spectral_radius", "class", "speed_bias", "least_damping",
                        "omega_s", "dc_sign", "observer"})
    ASSERT_GE(t.col(c), 0) << c;
  ASSERT_EQ(t.rows.size(), 16u);
  int unstable = 0;
  for (const auto& row : t.rows) {
    const double w = std::stod(row[t.col("speed")]), T = std::stod(row[t.col("torque")]);
    const double ws = std::stod(row[t.col("omega_s")]);
    const std::string cls = row[t.col("class")];
    const bool regen = w * T < 0;
    const bool inside = regen && std::fabs(w) < 0.16 && ws * w > 0;  // between omega_s = 0 and the band's outer edge
    if (inside) {
      EXPECT_EQ(cls, "unstable") << w << " " << T;
      EXPECT_GT(std::stod(row[t.col("max_real")]), 0);
      EXPECT_EQ(row[t.col("dc_sign")], "-1") << w << " " << T;
    } else {
      EXPECT_NE(cls, "unstable") << w << " " << T;
    }
    if (!regen) {
      EXPECT_EQ(cls, "stable") << w << " " << T;
    }
    unstable += cls == "unstable";
  }
  EXPECT_EQ(unstable, 4);  // +-0.03 and +-0.1 in regeneration; +-0.02 is outside omega_s = 0
  const std::string manifest = read_file(dir / "o" / "manifest.json");
  EXPECT_NE(manifest.find("\"command\": \"linearize\""), std::string::npos);
  // The headline number (smallest |omega_s| holding -0.74 p.u. over the
  // tolerance set): the classical AFO's is far from zero (about 0.16).
  const auto h = manifest.find("\"min_abs_omega_s\": ");
  ASSERT_NE(h, std::string::npos);
  const double head = std::stod(manifest.substr(h + 19, 30));
  EXPECT_GT(head, 0.1);
  EXPECT_LT(head, 0.25);
}

// The headline's torque, scan and tolerance set are study keys
// ([linear.headline]), read by linearize as given. A set of
// fewer errors cannot hold the torque at a higher |omega_s| than the whole
// set, and the manifest says which set and torque it used.
TEST(Linearize, HeadlineFollowsItsStudyKeys) {
  const fs::path dir = scratch_dir();
  write_file(dir / "study.toml", kMapStudy);
  const auto headline = [&](const std::string& out, std::vector<std::string> sets) {
    std::vector<std::string> args = {"linearize", (dir / "study.toml").string(), "--out", (dir / out).string(),
                                     "--quiet", "--no-render"};
    for (const std::string& kv : sets) args.insert(args.end(), {"--set", kv});
    const auto r = run_imrobust(args);
    EXPECT_EQ(r.status, 0) << r.err;
    return nlohmann::json::parse(read_file(dir / out / "manifest.json"))["linear"]["headline"];
  };
  const nlohmann::json whole = headline("whole", {});
  const nlohmann::json nominal =
      headline("nominal", {"linear.headline.Rs=0", "linear.headline.Rr=0", "linear.headline.Lm=0"});
  EXPECT_EQ(whole["tolerance_set"], "Rs, Rr of the model +-10 %, Lm +-5 % (8 corners and the nominal point)");
  EXPECT_EQ(nominal["tolerance_set"], "the nominal model only");
  for (const auto& [label, w] : whole["observers"].items()) {
    const nlohmann::json& n = nominal["observers"][label];
    ASSERT_TRUE(w["found"].get<bool>() && n["found"].get<bool>()) << label;
    EXPECT_LE(n["min_abs_omega_s"].get<double>(), w["min_abs_omega_s"].get<double>()) << label;
    EXPECT_LT(n["cells"].get<int>(), w["cells"].get<int>()) << label;
  }
  const nlohmann::json other = headline("other", {"linear.headline.torque=-0.5", "linear.headline.speed_step=0.01"});
  EXPECT_EQ(other["torque"].get<double>(), -0.5);
  EXPECT_NE(other["what"].get<std::string>().find("T = -0.5 p.u."), std::string::npos) << other["what"];
  EXPECT_NE(other["what"].get<std::string>().find("step 0.01;"), std::string::npos) << other["what"];
  const auto bad = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / "bad").string(), "--set",
                                 "linear.headline.speed_to=0.7"});
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("key 'linear.headline.speed_to': the scan runs down from speed_from (0.6)"), std::string::npos)
      << bad.err;
}

// A cell without an equilibrium (here beyond the torque limit) leaves what
// only an equilibrium has empty, rather than zeros a reader would take for
// omega_s = 0 or no speed bias; cells with one fill every column.
TEST(Linearize, CellsWithoutEquilibriumLeaveItsColumnsEmpty) {
  const fs::path dir = scratch_dir();
  write_file(dir / "study.toml", R"(
[study]
name = "lin_empty"
[grid]
speed = [0.3]
torque = [-0.75, 0.95]
[[observers]]
k_c = 0.0
)");
  const auto r = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / "o").string(), "--quiet",
                               "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  const Rows t = parse_csv(read_file(dir / "o" / "linear_map.csv"));
  ASSERT_EQ(t.rows.size(), 2u);
  const std::vector<std::string> of_equilibrium = {"speed_bias", "omega_s", "dc_sign", "omega_hat", "dc_gain", "torque_e"};
  const std::vector<std::string> of_spectrum = {"max_real", "spectral_radius", "least_damping", "least_damping_freq"};
  for (const auto& row : t.rows) {
    ASSERT_EQ(row.size(), t.cols.size());
    const bool beyond = row[t.col("torque")] == "0.95";
    EXPECT_EQ(row[t.col("class")], beyond ? "out_of_range" : "stable");
    EXPECT_EQ(row[t.col("equilibrium")], beyond ? "0" : "1");
    for (const auto& names : {of_equilibrium, of_spectrum})
      for (const std::string& c : names) {
        ASSERT_GE(t.col(c), 0) << c;
        EXPECT_EQ(row[t.col(c)].empty(), beyond) << c << " = '" << row[t.col(c)] << "'";
      }
  }
}

// Another registered observer linearizes with its own keys (they reach
// the nominal instance): the reduced-order observer is stable where the
// classical AFO is not, and its key changes its spectrum.
TEST(Linearize, OtherObserversLinearizeWithTheirKeys) {
  const fs::path dir = scratch_dir();
  write_file(dir / "study.toml", R"(
[study]
name = "lin_ro"
[grid]
speed = [0.05, 0.1]
torque = [-0.74]
[[observers]]
label = "ro"
kind = "reduced_order"
[[observers]]
label = "ro_fast"
kind = "reduced_order"
zeta = 0.4
)");
  const auto r = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / "o").string(), "--quiet",
                               "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  const Rows t = parse_csv(read_file(dir / "o" / "linear_map.csv"));
  ASSERT_EQ(t.rows.size(), 4u);
  std::map<std::string, double> max_real;
  for (const auto& row : t.rows) {
    EXPECT_EQ(row[t.col("class")], "stable") << row[t.col("observer")] << " " << row[t.col("speed")];
    max_real[row[t.col("observer")] + "@" + row[t.col("speed")]] = std::stod(row[t.col("max_real")]);
  }
  // The flux error decays at sigma = 0.5 Rr/Lr + zeta |w| where omega_s > sigma
  // (kernels/README.md).
  EXPECT_NEAR(max_real["ro@0.05"], -(0.5 * 0.032 / 2.04 + 0.2 * 0.05), 2e-4);
  EXPECT_NEAR(max_real["ro_fast@0.1"], -(0.5 * 0.032 / 2.04 + 0.4 * 0.1), 4e-4);
}

// reduced_order_rs's slowest mode away from omega_s = 0 is its Rs
// adaptation, at the quasi-static loop gain of kernels/README.md,
// 2 k_rs (Rr/Lr)(Lr/Lm) i_q^2 (to 10 %: the mode is 3 % slower at k_rs = 0.3
// and 7 % at 0.6, T = 0.35, as it nears the others): nothing at no load (Rs
// leaves no trace there), and within the classifier's 1e-3 below |T| ~ 0.3
// at k_rs = 0.3, the band of marginal cells in studies/baselines.toml's
// linear map.
TEST(Linearize, ReducedOrderRsSlowestModeIsTheRsAdaptationAtItsLoopGain) {
  const fs::path dir = scratch_dir();
  write_file(dir / "study.toml", R"(
[study]
name = "lin_rors"
[grid]
speed = [0.1, 0.3]
torque = [-0.35, -0.25, 0.0, 0.25, 0.35]
[[observers]]
label = "rors"
kind = "reduced_order_rs"
k_rs = 0.3
[[observers]]
label = "rors_fast"
kind = "reduced_order_rs"
k_rs = 0.6
)");
  const auto r = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / "o").string(), "--quiet",
                               "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  const Rows t = parse_csv(read_file(dir / "o" / "linear_map.csv"));
  ASSERT_EQ(t.rows.size(), 20u);
  const double Rr = 0.032, Lr = 2.04, Lm = 1.95;  // Table I; |psi| = 1
  for (const auto& row : t.rows) {
    const double k_rs = row[t.col("observer")] == "rors" ? 0.3 : 0.6, T = std::stod(row[t.col("torque")]);
    const double iq = T * Lr / Lm, rate = 2 * k_rs * (Rr / Lr) * (Lr / Lm) * iq * iq;
    const double s = std::stod(row[t.col("max_real")]);
    const std::string where = row[t.col("observer")] + " at " + row[t.col("speed")] + ", " + row[t.col("torque")];
    // The class is the sign, where it is known to the eigenvalue's accuracy:
    // at no load the Rs mode sits at +2e-8 to +2e-7 per p.u. time (the
    // sampled loop's own drift; a doubling time of 100 hours), which the
    // old fixed band of 1e-3 called marginal.
    EXPECT_LT(std::stod(row[t.col("max_real_tol")]), 1e-9) << where;
    if (T == 0) {
      EXPECT_LT(std::fabs(s), 1e-6) << where;
      EXPECT_EQ(row[t.col("class")], s > 0 ? "unstable" : "stable") << where;
    } else {
      EXPECT_NEAR(s, -rate, 0.1 * rate) << where;
      EXPECT_EQ(row[t.col("class")], "stable") << where;
    }
  }
}

// [linear.mismatch] defaults to the closed loop because that is what
// predicts the sensorless drive: at (0.05, -0.75) the robust AFO (Remark 4's
// filter) has a stable closed-loop equilibrium for model Rs ratios of 0.95
// and up, none below, and Monte Carlo on the same ratios (one sample each,
// Rs as a list) holds 0.95-1.25 and loses everything below. Above 1.25 the
// drive settles where the linearization says (its speed error is the
// equilibrium's bias) but its flux estimate is off by more than the lost
// threshold, so the outcome class calls it lost. The estimator analysis
// keeps an equilibrium further down.
TEST(Linearize, MismatchClosedLoopAgreesWithMonteCarloOnTheRsRange) {
  const fs::path dir = scratch_dir();
  const std::string observer = R"(
[[observers]]
label = "afo_robust"
k_c = 6.0
k_f = "sign_hat"
filter = "s_omega"
)";
  std::string ratios;
  std::vector<double> rs;
  for (int k = 0; k <= 20; ++k) {
    rs.push_back(0.5 + 0.05 * k);
    ratios += (k ? ", " : "") + std::to_string(rs.back());
  }
  write_file(dir / "lin.toml", std::string(R"(
[study]
name = "mm_lin"
[grid]
speed = [0.05]
torque = [-0.75]
[[linear.mismatch]]
speed = 0.05
torque = -0.75
params = ["Rs_ratio"]
values = [)") + ratios + R"(]
[[linear.mismatch]]
speed = 0.05
torque = -0.75
params = ["Rs_ratio"]
analysis = "estimator"
values = [)" + ratios + "]\n" + observer);
  write_file(dir / "mc.toml", std::string(R"(
[study]
name = "mm_mc"
[grid]
speed = [0.05]
torque = [-0.75]
[mc]
samples = 21
[uncertainty]
Rs = { list = [)") + ratios + "] }\n" + observer);
  ASSERT_EQ(run_imrobust({"linearize", (dir / "lin.toml").string(), "--out", (dir / "l").string(), "--quiet",
                          "--no-render"}).status, 0);
  ASSERT_EQ(run_imrobust({"run", (dir / "mc.toml").string(), "--out", (dir / "m").string(), "--quiet",
                          "--no-render"}).status, 0);
  const Rows e = parse_csv(read_file(dir / "l" / "estimation_error.csv"));
  std::map<int, bool> closed, estimator, simulated;
  for (const auto& row : e.rows) {
    const int k = int(std::lround((std::stod(row[e.col("ratio")]) - 0.5) / 0.05));
    const bool holds = row[e.col("equilibrium")] == "1" && row[e.col("class")] == "stable";
    (row[e.col("analysis")] == "closed_loop" ? closed : estimator)[k] = holds;
  }
  const Rows m = parse_csv(read_file(dir / "m" / "instances.csv"));
  std::map<int, double> settled_error;
  for (const auto& row : m.rows)
    if (row[m.col("observer")] == "afo_robust") {
      const std::string o = row[m.col("outcome")];
      const int k = std::stoi(row[m.col("sample")]);
      simulated[k] = o == "converged" || o == "biased";
      settled_error[k] = std::stod(row[m.col("speed_err_mean")]);
    }
  std::map<int, double> bias;
  for (const auto& row : e.rows)
    if (row[e.col("analysis")] == "closed_loop" && row[e.col("equilibrium")] == "1")
      bias[int(std::lround((std::stod(row[e.col("ratio")]) - 0.5) / 0.05))] = std::stod(row[e.col("speed_bias")]);
  ASSERT_EQ(closed.size(), 21u);
  ASSERT_EQ(simulated.size(), 21u);
  int closed_holds = 0, estimator_holds = 0;
  for (int k = 0; k <= 20; ++k) {
    closed_holds += closed[k], estimator_holds += estimator[k];
    if (k <= 15) {  // braced: EXPECT_* is an if/else inside (-Wdangling-else)
      EXPECT_EQ(closed[k], simulated[k]) << "Rs ratio " << 0.5 + 0.05 * k;
    }
    if (closed[k] && k != 10) {  // at the exact model both are O(1e-6)
      EXPECT_NEAR(settled_error[k], bias[k], 2e-4) << "Rs ratio " << 0.5 + 0.05 * k;
    }
  }
  EXPECT_FALSE(closed[8]);
  EXPECT_TRUE(closed[9]);
  EXPECT_TRUE(closed[20]);
  EXPECT_GT(estimator_holds, closed_holds + 3) << "the estimator analysis holds ratios the drive does not";
}

TEST(Linearize, FilesAreByteIdenticalForOneAndTwoThreads) {
  const fs::path dir = scratch_dir();
  write_file(dir / "study.toml", std::string(kMapStudy) + R"(
[[observers]]
label = "nafo"
kind = "nafo"
k_c = 6.0
[[linear.sweep]]
param = "speed"
values = { from = -1.0, to = 1.0, steps = 21 }
torque = 0.8
[[linear.sweep]]
observer = "nafo"
param = ["c_psi", "k_c"]
values = [0.5, 1.0, 5.0]
speed = 0.03
torque = -0.8
)");
  for (const char* n : {"1", "2"}) {
    const auto r = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / n).string(), "--quiet",
                                 "--no-render", "--threads", n});
    ASSERT_EQ(r.status, 0) << r.err;
  }
  for (const char* f : {"linear_map.csv", "spectra.csv"}) {
    const std::string a = read_file(dir / "1" / f), b = read_file(dir / "2" / f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_EQ(a, b) << f;
  }
  const Rows s = parse_csv(read_file(dir / "1" / "spectra.csv"));
  for (const char* c : {"sweep", "observer", "param", "value", "index", "re_s", "im_s", "re_z", "im_z"})
    EXPECT_GE(s.col(c), 0) << c;
  // The classical AFO has an equilibrium at every speed of the sweep: 21 x 5
  // eigenvalues; the NAFO's four per point where it has one (no row where not).
  std::size_t afo = 0, nafo = 0;
  for (const auto& row : s.rows) (row[s.col("observer")] == "classical" ? afo : nafo) += 1;
  EXPECT_EQ(afo, 21u * 5);
  EXPECT_EQ(nafo % 4, 0u);
  EXPECT_GE(nafo, 3u * 4);
}

TEST(Linearize, BadAnalysisIsRefusedWithFileLineAndKeyAndNothingWritten) {
  const fs::path dir = scratch_dir();
  write_file(dir / "study.toml", "[study]\nname = \"bad\"\n\n[linear]\nanalysis = \"closed\"\n");
  const auto r = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / "o").string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find((dir / "study.toml").string() + ":5:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("linear.analysis"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "o"));
  // An unknown sweep parameter, the same way.
  write_file(dir / "study2.toml", "[linear.sweep]\nparam = \"kc\"\nvalues = [1.0]\n");
  const auto r2 = run_imrobust({"validate", (dir / "study2.toml").string()});
  EXPECT_EQ(r2.status, 2);
  EXPECT_NE(r2.err.find("study2.toml:2:"), std::string::npos) << r2.err;
  EXPECT_NE(r2.err.find("linear.sweep.param"), std::string::npos) << r2.err;
}

// Parameter Monte Carlo per cell: with the model exact every sample is the
// nominal cell (fraction 0 or 1 as its class); with model errors the
// fractions lie between, are the same for any thread count, and uncertain
// inverter quantities (no equilibrium to linearize) are refused.
TEST(Linearize, MonteCarloFractionOfUnstableSamplesPerCell) {
  const fs::path dir = scratch_dir();
  const std::string base = std::string(kMapStudy) + "[linear]\nmonte_carlo = true\n[mc]\nsamples = 6\n";
  write_file(dir / "exact.toml", base);
  auto r = run_imrobust({"linearize", (dir / "exact.toml").string(), "--out", (dir / "e").string(), "--quiet",
                         "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  Rows t = parse_csv(read_file(dir / "e" / "linear_map.csv"));
  for (const char* c : {"mc_samples", "mc_unstable", "mc_not_stable", "mc_no_equilibrium", "mc_max_real"})
    ASSERT_GE(t.col(c), 0) << c;
  for (const auto& row : t.rows) {
    EXPECT_EQ(row[t.col("mc_samples")], "6");
    const std::string cls = row[t.col("class")];
    EXPECT_EQ(std::stod(row[t.col("mc_unstable")]), cls == "unstable" ? 1.0 : 0.0) << row[0] << " " << row[1];
    EXPECT_EQ(std::stod(row[t.col("mc_not_stable")]), cls == "stable" ? 0.0 : 1.0) << row[0] << " " << row[1];
    if (cls == "stable" || cls == "unstable") {
      EXPECT_EQ(row[t.col("mc_max_real")], row[t.col("max_real")]);
    }
  }
  // Rs of the model +-30 %: near the band's edges some samples fall on
  // either side.
  write_file(dir / "mc.toml", base + "[uncertainty]\nRs = { uniform = 0.3 }\nRr = { uniform = 0.1 }\n");
  for (const char* n : {"1", "2"}) {
    r = run_imrobust({"linearize", (dir / "mc.toml").string(), "--out", (dir / n).string(), "--quiet", "--no-render",
                      "--threads", n});
    ASSERT_EQ(r.status, 0) << r.err;
  }
  EXPECT_EQ(read_file(dir / "1" / "linear_map.csv"), read_file(dir / "2" / "linear_map.csv"));
  t = parse_csv(read_file(dir / "1" / "linear_map.csv"));
  int partial = 0;
  for (const auto& row : t.rows) {
    const double f = std::stod(row[t.col("mc_not_stable")]);
    EXPECT_GE(f, 0.0);
    EXPECT_LE(f, 1.0);
    EXPECT_GE(f, std::stod(row[t.col("mc_unstable")]));
    partial += f > 0 && f < 1;
    // Deep in motoring every sample is stable.
    if (std::fabs(std::stod(row[0])) > 0.2 && std::stod(row[0]) * std::stod(row[1]) > 0) {
      EXPECT_EQ(f, 0.0);
    }
  }
  EXPECT_GE(partial, 1);
  EXPECT_NE(read_file(dir / "1" / "manifest.json").find("\"sample_cells_per_s\""), std::string::npos);
  // Dead time under Monte Carlo: refused, naming the key, nothing written.
  write_file(dir / "bad.toml", base + "[uncertainty.inverter]\ndead_voltage = { uniform = 0.01 }\n");
  r = run_imrobust({"linearize", (dir / "bad.toml").string(), "--out", (dir / "b").string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("linear.monte_carlo"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "b"));
}

// The adaptation loop's frequency response and the steady-state speed error
// under a model error, into their own files.
TEST(Linearize, AdaptationTransferFunctionAndEstimationErrorFiles) {
  const fs::path dir = scratch_dir();
  write_file(dir / "study.toml", std::string(kMapStudy) + R"(
[[linear.tf]]
speed = 0.1
torque = -0.75
steps = 31
[[linear.tf]]
speed = 0.3
torque = -0.75
w_min = 1e-4
w_max = 1.0
steps = 11
[[linear.mismatch]]
speed = 0.3
torque = -0.75
params = ["Rs_ratio", "Rr_ratio"]
values = [0.9, 1.0, 1.1]
)");
  const auto r = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / "o").string(), "--quiet",
                               "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  const Rows tf = parse_csv(read_file(dir / "o" / "adaptation_tf.csv"));
  for (const char* c : {"tf", "observer", "w", "re_g", "im_g", "abs_g", "phase_deg", "dc_gain", "class"})
    ASSERT_GE(tf.col(c), 0) << c;
  ASSERT_EQ(tf.rows.size(), 31u + 11u);
  // Inside the band (0.1) the DC gain is negative and the cell unstable,
  // outside (0.3) positive and stable; the lowest frequency approaches G(0).
  for (const auto& row : tf.rows) {
    const bool in_band = row[tf.col("tf")] == "0";
    EXPECT_EQ(row[tf.col("class")], in_band ? "unstable" : "stable");
    const double g0 = std::stod(row[tf.col("dc_gain")]);
    EXPECT_TRUE(in_band ? g0 < 0 : g0 > 0) << g0;
  }
  const auto& lo = tf.rows[31];
  EXPECT_DOUBLE_EQ(std::stod(lo[tf.col("w")]), 1e-4);
  EXPECT_NEAR(std::stod(lo[tf.col("re_g")]), std::stod(lo[tf.col("dc_gain")]), 1e-2 * std::fabs(std::stod(lo[tf.col("dc_gain")])));
  EXPECT_DOUBLE_EQ(std::stod(tf.rows[30][tf.col("w")]), 10.0);

  const Rows e = parse_csv(read_file(dir / "o" / "estimation_error.csv"));
  for (const char* c : {"mismatch", "observer", "param", "ratio", "class", "equilibrium", "speed_bias"})
    ASSERT_GE(e.col(c), 0) << c;
  ASSERT_EQ(e.rows.size(), 6u);
  std::map<std::pair<std::string, std::string>, double> bias;
  for (const auto& row : e.rows) {
    ASSERT_EQ(row[e.col("equilibrium")], "1");
    bias[{row[e.col("param")], row[e.col("ratio")]}] = std::stod(row[e.col("speed_bias")]);
  }
  // Exact model: only the sampling's O(Ts) bias; a 10 % resistance error
  // moves the estimate by more than 1e-3 p.u., in opposite directions for
  // -10 % and +10 %.
  for (const char* p : {"Rs_ratio", "Rr_ratio"}) {
    EXPECT_LT(std::fabs(bias[{p, "1"}]), 3e-3) << p;
    const double d_lo = bias[{p, "0.9"}] - bias[{p, "1"}], d_hi = bias[{p, "1.1"}] - bias[{p, "1"}];
    EXPECT_GT(std::fabs(d_lo), 1e-3) << p;
    EXPECT_LT(d_lo * d_hi, 0) << p;
  }
}

// Where the linear map is clear (unstable with a growth rate well above the
// tolerance, or stable with a margin), the nonlinear simulation of the same
// cells (exact parameters, one sample) says the same.
TEST(Linearize, NonlinearMonteCarloAgreesWhereTheLinearMapIsClear) {
  const fs::path dir = scratch_dir();
  write_file(dir / "study.toml", R"(
[study]
name = "agree"
[grid]
speed = [-0.3, 0.1, 0.3]
torque = [-0.75, 0.75]
[mc]
samples = 1
[run]
duration = 4.0
[[observers]]
label = "classical"
k_c = 0.0
)");
  const auto l = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / "lin").string(), "--quiet",
                               "--no-render"});
  ASSERT_EQ(l.status, 0) << l.err;
  const auto m = run_imrobust({"run", (dir / "study.toml").string(), "--out", (dir / "mc").string(), "--quiet",
                               "--no-render"});
  ASSERT_EQ(m.status, 0) << m.err;
  const Rows lin = parse_csv(read_file(dir / "lin" / "linear_map.csv"));
  const Rows mc = parse_csv(read_file(dir / "mc" / "map.csv"));
  std::map<std::pair<std::string, std::string>, double> p;
  for (const auto& row : mc.rows) p[{row[mc.col("speed")], row[mc.col("torque")]}] = std::stod(row[mc.col("p_unstable")]);
  int clear = 0, unstable = 0;
  for (const auto& row : lin.rows) {
    const double mr = std::stod(row[lin.col("max_real")]);
    const auto key = std::make_pair(row[lin.col("speed")], row[lin.col("torque")]);
    ASSERT_TRUE(p.count(key));
    if (mr > 5e-3) {
      EXPECT_EQ(p[key], 1.0) << key.first << " " << key.second << " max_real " << mr;
      ++clear, ++unstable;
    } else if (mr < -2e-2) {
      EXPECT_EQ(p[key], 0.0) << key.first << " " << key.second << " max_real " << mr;
      ++clear;
    }
  }
  EXPECT_GE(clear, 5);
  EXPECT_EQ(unstable, 1);  // (0.1, -0.75)
}

}  // namespace
