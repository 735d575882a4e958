// A small study end to end through the command line: the expected cells,
// the contract's files and columns, and the physics the kernel tests found:
// in the regenerating cell (omega = 0.05, T = -0.75) the classical AFO loses
// the flux while the robust AFO (k_c = 6) converges.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "kernels/machine.h"
#include "engine/figures/render.h"

namespace {

namespace fs = std::filesystem;
using imr::test::read_file;
using imr::test::run_imrobust;

using imr::test::read_csv;
using Row = imr::test::CsvRow;

const char* kStudy = R"(
[study]
name = "regenerating"
[grid]
speed = [0.05, 0.1]
torque = [-0.75, 0.5]
[mc]
samples = 2
[run]
duration = 2.5
[[observers]]
label = "afo_classical"
k_c = 0.0
[[observers]]
label = "afo_robust"
k_c = 6.0
k_f = "sign_hat"
filter = "s_omega"
# The robust AFO as the rotated-error law: atan(6) degrees, gamma = 0.8 / cos.
[[observers]]
label = "afo_shift"
shift_angle = 80.53767779197439
gamma = 4.866210024238576
filter = "s_omega"
)";

class EndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // ctest runs each test in its own process, in parallel: one directory per process.
    dir_ = new fs::path(fs::temp_directory_path() / "imrobust_engine_test" /
                        ("EndToEnd." + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    imr::test::write_file(*dir_ / "study.toml", kStudy);
    result_ = new imr::test::CommandResult(
        run_imrobust({"run", (*dir_ / "study.toml").string(), "--out", (*dir_ / "out").string(), "--no-render"}));
  }
  static void TearDownTestSuite() {
    if (!::testing::Test::HasFailure()) fs::remove_all(*dir_);
  }
  static fs::path* dir_;
  static imr::test::CommandResult* result_;
  static Row cell(const std::string& obs, const std::string& speed, const std::string& torque) {
    for (const Row& r : read_csv(*dir_ / "out" / "map.csv"))
      if (r.at("observer") == obs && r.at("speed") == speed && r.at("torque") == torque) return r;
    ADD_FAILURE() << "no row " << obs << " " << speed << " " << torque;
    return {};
  }
};
fs::path* EndToEnd::dir_ = nullptr;
imr::test::CommandResult* EndToEnd::result_ = nullptr;

TEST_F(EndToEnd, RunsAndWritesTheContractFiles) {
  ASSERT_EQ(result_->status, 0) << result_->err;
  for (const char* f : {"map.csv", "observers.csv", "manifest.json", "samples.csv", "instances.csv"})
    EXPECT_TRUE(fs::exists(*dir_ / "out" / f)) << f;
  const std::string head = read_file(*dir_ / "out" / "map.csv").substr(0, 200);
  EXPECT_EQ(head.rfind("speed,torque,samples,unstable,p_unstable,err_ss_mean,err_ss_p95,err_ss_max,te_ripple_mean", 0), 0u)
      << head;
  // Progress went to stderr (plain lines: not a terminal) and the summary line.
  EXPECT_NE(result_->err.find("imrobust:"), std::string::npos);
}

// observers.csv: one row per observer, its numbers those of map.csv's rows.
TEST_F(EndToEnd, ObserverTableSummarizesTheMap) {
  const auto table = read_csv(*dir_ / "out" / "observers.csv");
  const auto rows = read_csv(*dir_ / "out" / "map.csv");
  ASSERT_EQ(table.size(), 3u);
  for (const Row& t : table) {
    int cells = 0, stable = 0;
    double p_sum = 0, worst = 0;
    for (const Row& r : rows) {
      if (r.at("observer") != t.at("observer") || r.at("feasible") != "1") continue;
      ++cells;
      p_sum += std::stod(r.at("p_unstable"));
      if (r.at("unstable") == "0") ++stable, worst = std::max(worst, std::stod(r.at("err_ss_max")));
    }
    EXPECT_EQ(std::stoi(t.at("feasible_cells")), cells) << t.at("observer");
    EXPECT_EQ(std::stoi(t.at("stable_cells")), stable) << t.at("observer");
    EXPECT_NEAR(std::stod(t.at("unstable_fraction")), p_sum / cells, 1e-15) << t.at("observer");
    if (stable > 0) {
      EXPECT_EQ(std::stod(t.at("worst_err_ss_max")), worst) << t.at("observer");
    }
  }
}

TEST_F(EndToEnd, HasOneRowPerObserverAndCell) {
  const auto rows = read_csv(*dir_ / "out" / "map.csv");
  EXPECT_EQ(rows.size(), 3u * 2u * 2u);
  for (const Row& r : rows) EXPECT_EQ(r.at("samples"), "2");
}

TEST_F(EndToEnd, ClassicalAfoIsUnstableInTheRegeneratingCell) {
  const Row r = cell("afo_classical", "0.05", "-0.75");
  EXPECT_EQ(r.at("p_unstable"), "1") << "outcomes: converged " << r.at("converged") << " biased " << r.at("biased");
  EXPECT_EQ(r.at("feasible"), "1");  // the drive can hold the point; the observer cannot
}

TEST_F(EndToEnd, RobustAfoConvergesInTheRegeneratingCell) {
  const Row r = cell("afo_robust", "0.05", "-0.75");
  EXPECT_EQ(r.at("p_unstable"), "0");
  EXPECT_LT(std::stod(r.at("err_ss_max")), 0.05);
}

// The shift-angle law of refs. [1], [2] at phi = atan(6) is the robust AFO:
// the same cells, to rounding (tan(atan(6)) and the cos product are not 6
// and 0.8 to the last bit).
TEST_F(EndToEnd, ShiftAngleAtAtanSixIsTheRobustAfo) {
  for (const char* speed : {"0.05", "0.1"})
    for (const char* torque : {"-0.75", "0.5"}) {
      const Row r = cell("afo_robust", speed, torque), s = cell("afo_shift", speed, torque);
      EXPECT_EQ(s.at("p_unstable"), r.at("p_unstable")) << speed << " " << torque;
      if (r.at("unstable") != "0") continue;
      for (const char* col : {"err_ss_mean", "err_ss_max", "err_signed_mean", "torque_err_mean"})
        EXPECT_NEAR(std::stod(s.at(col)), std::stod(r.at(col)), 1e-9) << col << " " << speed << " " << torque;
    }
  EXPECT_EQ(cell("afo_shift", "0.05", "-0.75").at("p_unstable"), "0");
}

TEST_F(EndToEnd, BothAreStableMotoring) {
  for (const char* obs : {"afo_classical", "afo_robust"}) {
    const Row r = cell(obs, "0.1", "0.5");
    EXPECT_EQ(r.at("p_unstable"), "0") << obs;
    EXPECT_NEAR(std::stod(r.at("speed_true")), 0.1, 1e-9) << obs;  // dynamometer: speed imposed
  }
}

TEST_F(EndToEnd, ManifestRecordsHorizonSeedAndRates) {
  const auto j = nlohmann::json::parse(read_file(*dir_ / "out" / "manifest.json"));
  EXPECT_EQ(j["seed"], 1);
  EXPECT_EQ(j["horizon"]["duration_s"], 2.5);
  EXPECT_EQ(j["initial_error"]["speed_error_pu"], 0.02);
  EXPECT_EQ(j["study"]["observer"]["gamma"], 0.8);  // defaults filled in
  EXPECT_EQ(j["counts"]["instances"], 3 * 4 * 2);
  EXPECT_GT(j["run"]["instance_steps_per_s"].get<double>(), 0);
  EXPECT_EQ(j["run"]["instance_steps_computed"], j["run"]["instance_steps"]);  // a whole run computes every cell
  EXPECT_FALSE(j["build"]["flags"].get<std::string>().empty());
  EXPECT_EQ(j["build"]["lane_width"], 8);
}

TEST(Simulate, WritesATrace) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml", kStudy);
  const auto r = run_imrobust({"simulate", (dir / "study.toml").string(), "--speed", "0.05", "--torque", "-0.75",
                               "--sample", "0", "--out", (dir / "sim").string(), "--set", "run.duration=0.5",
                               "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = read_csv(dir / "sim" / "trace.csv");
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows.front().count("omega_hat"), 1u);
  EXPECT_TRUE(fs::exists(dir / "sim" / "manifest.json"));
}

// Each decimated row carries the extremes of its window (what the trace
// figures draw): against the same run recorded at every sample, row k's
// *_min and *_max are the extremes of samples 10k .. 10k+9, and its value the
// first of them.
TEST(Simulate, DecimatedRowsCarryTheirWindowsExtremes) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml", kStudy);
  for (const char* every : {"1", "10"}) {
    const auto r = run_imrobust({"simulate", (dir / "study.toml").string(), "--speed", "0.05", "--torque", "-0.75",
                                 "--sample", "0", "--out", (dir / every).string(), "--set", "run.duration=0.3",
                                 "--set", std::string("output.trace_every=") + every, "--quiet", "--no-render"});
    ASSERT_EQ(r.status, 0) << r.err;
  }
  const auto all = read_csv(dir / "1" / "trace.csv"), decimated = read_csv(dir / "10" / "trace.csv");
  std::size_t checked = 0, widened = 0;
  for (const char* observer : {"afo", "sensored"}) {
    std::vector<const imr::test::CsvRow*> a, d;
    for (const auto& row : all)
      if (row.at("observer") == observer) a.push_back(&row);
    for (const auto& row : decimated)
      if (row.at("observer") == observer) d.push_back(&row);
    ASSERT_EQ(d.size(), (a.size() + 9) / 10) << observer;
    for (std::size_t k = 0; k < d.size(); ++k)
      for (const char* col : {"omega_hat", "te", "s_omega", "psi_sq"}) {
        double lo = INFINITY, hi = -INFINITY;
        for (std::size_t j = 10 * k; j < std::min(a.size(), 10 * k + 10); ++j) {
          const double v = std::stod(a[j]->at(col));
          lo = std::min(lo, v), hi = std::max(hi, v);
          // At every sample each row's extremes are its value.
          EXPECT_EQ(a[j]->at(std::string(col) + "_min"), a[j]->at(col));
        }
        EXPECT_EQ(d[k]->at(col), a[10 * k]->at(col));
        EXPECT_EQ(std::stod(d[k]->at(std::string(col) + "_min")), lo) << observer << " " << col << " row " << k;
        EXPECT_EQ(std::stod(d[k]->at(std::string(col) + "_max")), hi) << observer << " " << col << " row " << k;
        widened += hi > lo;
        ++checked;
      }
  }
  EXPECT_GT(checked, 100u);
  EXPECT_GT(widened, checked / 2);  // the windows are not flat: the check can fail
}

// studies/deadtime_offset.toml's finding: 0.2 % current-sensor noise alone
// makes the unfiltered k_c s_omega term of the robust AFO and the NAFO jitter
// the speed estimate beyond the oscillation band (peak-to-peak 0.05) at a
// motoring cell both hold without noise; the jitter is zero-mean (the mean
// error is that of the noise-free run) and Remark 4's s_omega filter removes it.
TEST(SensorNoise, UnfilteredRobustTermsJitterPastTheOscillationBandAndTheFilterRemovesIt) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml", R"(
[study]
name = "sensor_noise"
[sensors]
noise = 0.002
[grid]
speed = [0.1]
torque = [0.5]
[mc]
samples = 4
[[observers]]
label = "afo_robust"
k_c = 6.0
k_f = "sign_hat"
[[observers]]
label = "afo_robust_filt"
k_c = 6.0
k_f = "sign_hat"
filter = "s_omega"
[[observers]]
label = "nafo"
kind = "nafo"
gamma = 1.0
k_c = 6.0
k_f = "sign_hat"
[[observers]]
label = "nafo_filt"
kind = "nafo"
gamma = 1.0
k_c = 6.0
k_f = "sign_hat"
filter = "s_omega"
)");
  std::map<std::string, Row> noisy, quiet;
  for (const auto& [out, noise] : {std::pair{&noisy, "0.002"}, std::pair{&quiet, "0.0"}}) {
    const fs::path o = dir / (std::string("out_") + noise);
    const auto r = run_imrobust({"run", (dir / "study.toml").string(), "--out", o.string(), "--quiet", "--no-render",
                                 "--set", std::string("sensors.noise=") + noise});
    ASSERT_EQ(r.status, 0) << r.err;
    for (const Row& row : read_csv(o / "map.csv")) (*out)[row.at("observer")] = row;
  }
  for (const char* obs : {"afo_robust", "nafo"}) {
    EXPECT_EQ(quiet.at(obs).at("converged"), "4") << obs;
    EXPECT_EQ(noisy.at(obs).at("oscillating"), "4") << obs;
    EXPECT_EQ(noisy.at(obs).at("diverged"), "0") << obs;
    EXPECT_NEAR(std::stod(noisy.at(obs).at("err_signed_mean")), std::stod(quiet.at(obs).at("err_signed_mean")), 1e-3)
        << obs;
  }
  for (const char* obs : {"afo_robust_filt", "nafo_filt"}) {
    EXPECT_EQ(noisy.at(obs).at("converged"), "4") << obs;
    EXPECT_LT(std::stod(noisy.at(obs).at("err_ss_max")), 0.025) << obs;
  }
}

// samples.csv carries what reaches the model: Rs and Rr times the
// temperature's factor, Ls and Lr from Lm and the leakages, as model/plant
// on either side; instances.csv leaves a frozen lane's metrics empty.
TEST(RunFiles, SamplesCarryTheModelsRatiosAndFrozenLanesHaveNoMetrics) {
  const fs::path dir = imr::test::scratch_dir();
  const imr::MachineParams<double> m = imr::table1_pu();
  const double ls = m.Ls - m.Lm, lr = m.Lr - m.Lm, alpha = 0.00393;
  for (const char* side : {"model", "plant"}) {
    imr::test::write_file(dir / "s.toml",
                          std::string("[grid]\nspeed = [0.15]\ntorque = [-0.35]\n[mc]\nsamples = 6\n[run]\nduration = 1.0\n"
                                      "[uncertainty]\nside = \"") + side +
                              "\"\nRs = { list = [0.6, 1.0, 1.1, 0.9, 0.65, 1.05] }\nLm = { uniform = 0.1 }\n"
                              "Lsigma_s = { uniform = 0.2 }\ntemperature = { uniform = 40.0 }\n"
                              "[[observers]]\nlabel = \"afo_classical\"\nkind = \"afo\"\nk_c = 0.0\n");
    const fs::path out = dir / side;
    const auto r = run_imrobust({"run", (dir / "s.toml").string(), "--out", out.string(), "--quiet", "--no-render",
                                 "--set", "output.instances=true"});
    ASSERT_EQ(r.status, 0) << r.err;
    const bool model = std::string(side) == "model";
    for (const Row& row : read_csv(out / "samples.csv")) {
      const double heat = 1 + alpha * std::stod(row.at("temperature"));
      EXPECT_NEAR(std::stod(row.at("temperature_factor")), heat, 1e-15);
      // The ratio columns are model/plant already; the factor is on the drawn side.
      const double rs = std::stod(row.at("Rs_ratio")), lm = std::stod(row.at("Lm_ratio")),
                   sig = std::stod(row.at("Lsigma_s_ratio"));
      EXPECT_NEAR(std::stod(row.at("model_plant_Rs")), model ? rs * heat : rs / heat, 1e-12) << side;
      EXPECT_NEAR(std::stod(row.at("model_plant_Rr")), model ? heat : 1 / heat, 1e-12) << side;
      // On the plant side the drawn inductances divide: (Lm + ls) / (Lm / lm' + ls / sig').
      const double ls_ratio = model ? (m.Lm * lm + ls * sig) / (m.Lm + ls) : (m.Lm + ls) / (m.Lm / lm + ls / sig);
      EXPECT_NEAR(std::stod(row.at("model_plant_Ls")), ls_ratio, 1e-12) << side;
      EXPECT_NEAR(std::stod(row.at("model_plant_Lr")), model ? (m.Lm * lm + lr) / (m.Lm + lr) : (m.Lm + lr) / (m.Lm / lm + lr),
                  1e-12)
          << side;
      EXPECT_EQ(row.at("model_plant_J"), "1");
    }
    int frozen = 0;
    for (const Row& row : read_csv(out / "instances.csv")) {
      if (row.at("observer") == "sensored") continue;
      const bool early = row.at("outcome") == "diverged" && std::stod(row.at("decided_at")) < 1.0;
      frozen += early;
      for (const char* c : {"speed_err_mean", "growth_rate", "final_error", "speed_true", "flux_mag_err"})
        EXPECT_EQ(row.at(c).empty(), early) << side << " sample " << row.at("sample") << " " << c;
    }
    if (model) {
      EXPECT_GT(frozen, 0);  // the model's Rs 40 % low at 0.15 p.u. regenerating
    }
  }
}

// kernels/README.md, "Zero speed": at w = 0 the robust AFO with
// k_f = sgn(w^) loses the samples whose model Rs is above the plant's (the
// Rs error picks the estimate's side of the sign rule); (30)'s k_f = w^,
// which vanishes there, holds them as the classical law does.
TEST(ZeroSpeed, SignRuleLosesTheSamplesWithTheRsOverestimated) {
  const fs::path dir = imr::test::scratch_dir();
  const auto r = run_imrobust({"run", std::string(IMROBUST_STUDIES) + "/zero_speed.toml", "--out", (dir / "o").string(),
                               "--quiet", "--no-render", "--set", "grid.torque=[-0.55, 0.45]", "--set", "mc.samples=16"});
  ASSERT_EQ(r.status, 0) << r.err;
  std::map<std::string, double> rs;
  for (const Row& row : read_csv(dir / "o" / "samples.csv")) rs[row.at("sample")] = std::stod(row.at("Rs_ratio"));
  std::map<std::string, int> lost, runs, lost_above, runs_above;
  for (const Row& row : read_csv(dir / "o" / "instances.csv")) {
    const std::string& o = row.at("observer");
    if (o == "sensored") continue;
    const bool bad = row.at("outcome") == "diverged" || row.at("outcome") == "oscillating" || row.at("outcome") == "limit";
    const bool above = rs.at(row.at("sample")) > 1.0;
    runs[o] += 1, lost[o] += bad;
    runs_above[o] += above, lost_above[o] += bad && above;
  }
  const std::string sh = "kf_sign_hat";
  EXPECT_GE(lost_above[sh], 3 * runs_above[sh] / 4) << lost_above[sh] << " of " << runs_above[sh];
  EXPECT_LE(lost[sh] - lost_above[sh], 2) << "of " << runs[sh] - runs_above[sh] << " with Rs below the plant's";
  EXPECT_LE(lost["kf_omega_hat"], 2);
  EXPECT_LE(lost["afo_classical"], 2);
  EXPECT_EQ(lost["kf_sign_hat_hysteresis"], lost["kf_sign_hat"]);
  // A fixed sign loses every sample on one torque side.
  EXPECT_GE(lost["kf_plus"], 16);
  EXPECT_GE(lost["kf_minus"], 16);
}

TEST(DefaultStudy, ValidatesAndEveryShippedStudyToo) {
  EXPECT_EQ(run_imrobust({"validate", std::string(IMROBUST_STUDIES) + "/default.toml"}).status, 0);
  for (const auto& e : fs::directory_iterator(IMROBUST_STUDIES))
    if (e.path().extension() == ".toml") {
      const auto r = run_imrobust({"validate", e.path().string()});
      EXPECT_EQ(r.status, 0) << e.path() << "\n" << r.err;
    }
}

}  // namespace

namespace {

TEST(Render, RunDrawsThePanelAndRenderRedrawsItFromTheCsv) {
  if (!imr::engine::rendering_available()) GTEST_SKIP() << "built without plots";
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml", kStudy);
  const fs::path out = dir / "out";
  const auto r = run_imrobust({"run", (dir / "study.toml").string(), "--out", out.string(), "--quiet", "--set",
                               "run.duration=0.5", "--set", "grid.torque=[-0.75, 0.0, 0.5]"});
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_TRUE(fs::exists(out / "map.png"));
  EXPECT_TRUE(fs::exists(out / "map_afo_classical_p_unstable.png"));
  const auto manifest = nlohmann::json::parse(read_file(out / "manifest.json"));
  EXPECT_NE(std::find(manifest["files"].begin(), manifest["files"].end(), "map.png"), manifest["files"].end());
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().extension() == ".png") fs::remove(e.path());
  const auto again = run_imrobust({"render", out.string()});
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_TRUE(fs::exists(out / "map.png"));
  EXPECT_TRUE(fs::exists(out / "map_afo_robust_p_unstable.png"));
}

TEST(Render, NoMapIsBadUsage) {
  const fs::path dir = imr::test::scratch_dir();
  EXPECT_EQ(run_imrobust({"render", dir.string()}).status, 2);
}

}  // namespace

namespace {

std::string step_study(const char* rs, bool stepped) {
  return std::string(R"(
[study]
name = "plant_step"
[uncertainty]
side = "plant"
Rs = { list = [)") + rs + "] }\n" + (stepped ? "step_at = 1.0\n" : "") + R"(
[grid]
speed = [0.5]
torque = [0.5]
[mc]
samples = 1
[run]
duration = 2.0
[[observers]]
label = "afo"
k_c = 0.0
)";
}

}  // namespace

// uncertainty.step_at: the plant runs nominal until the step, then with the
// drawn parameters (Table III steps Rs in operation). Before the step the
// trace is the nominal run's to the bit; after it the drive settles where
// the error present from the start leaves it (the steady state does not
// remember how it got there).
TEST(PlantStep, PlantIsNominalBeforeTheStepAndSettlesLikeTheErrorFromStart) {
  const fs::path dir = imr::test::scratch_dir();
  const std::pair<const char*, std::string> runs[] = {{"nominal", step_study("1.0", false)},
                                                      {"stepped", step_study("2.85", true)},
                                                      {"start", step_study("2.85", false)}};
  for (const auto& [name, text] : runs) {
    imr::test::write_file(dir / (std::string(name) + ".toml"), text);
    const auto r = run_imrobust({"simulate", (dir / (std::string(name) + ".toml")).string(), "--speed", "0.5",
                                 "--torque", "0.5", "--out", (dir / name).string(), "--quiet", "--no-render",
                                 "--set", "output.trace_every=1"});
    ASSERT_EQ(r.status, 0) << name << ": " << r.err;
  }
  const auto nominal = read_csv(dir / "nominal" / "trace.csv"), stepped = read_csv(dir / "stepped" / "trace.csv");
  ASSERT_EQ(nominal.size(), stepped.size());
  std::size_t before = 0, differ_after = 0;
  for (std::size_t k = 0; k < nominal.size(); ++k) {
    if (nominal[k].at("observer") != "afo") continue;
    const double t = std::stod(nominal[k].at("t"));
    if (t < 1.0 - 1e-9) {
      ++before;
      EXPECT_EQ(nominal[k].at("omega_hat"), stepped[k].at("omega_hat")) << "t = " << t;
      EXPECT_EQ(nominal[k].at("i_err_a"), stepped[k].at("i_err_a")) << "t = " << t;
    } else if (t > 1.01) {
      differ_after += nominal[k].at("omega_hat") != stepped[k].at("omega_hat");
    }
  }
  EXPECT_GT(before, 6000u);
  EXPECT_GT(differ_after, 6000u);
  auto mean_error = [&](const char* name) {
    for (const Row& r : read_csv(dir / name / "instances.csv"))
      if (r.at("observer") == "afo") return std::stod(r.at("speed_err_mean"));
    ADD_FAILURE() << name;
    return 0.0;
  };
  EXPECT_GT(std::fabs(mean_error("stepped")), 1e-3);  // the error is felt
  EXPECT_NEAR(mean_error("stepped"), mean_error("start"), 2e-4);
}

TEST(PlantStep, NeedsThePlantSideAndAWindowAfterIt) {
  const fs::path dir = imr::test::scratch_dir();
  std::string model = step_study("2.85", true);
  model.replace(model.find("side = \"plant\""), 14, "side = \"model\"");
  imr::test::write_file(dir / "model.toml", model);
  auto r = run_imrobust({"validate", (dir / "model.toml").string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("uncertainty.step_at"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("side = \"plant\""), std::string::npos) << r.err;
  imr::test::write_file(dir / "late.toml", step_study("2.85", true));
  r = run_imrobust({"validate", (dir / "late.toml").string(), "--set", "uncertainty.step_at=1.8"});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("must start after the step at 1.8 s"), std::string::npos) << r.err;
}

// A one-cell study's map would be one colour: run writes the cell's traces
// (every observer, the first samples) and table.md, and draws no map.
TEST(OneCellRun, WritesTracesAndATableInsteadOfAMap) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "one.toml", step_study("2.85", true));
  const auto r = run_imrobust({"run", (dir / "one.toml").string(), "--out", (dir / "out").string(), "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto trace = read_csv(dir / "out" / "trace.csv");
  std::size_t afo = 0, sensored = 0;
  for (const Row& row : trace) afo += row.at("observer") == "afo", sensored += row.at("observer") == "sensored";
  EXPECT_GT(afo, 1000u);
  EXPECT_EQ(afo, sensored);
  const std::string table = read_file(dir / "out" / "table.md");
  EXPECT_NE(table.find("| afo | 0 | "), std::string::npos) << table;
  // The table's outcome is map.csv's.
  const auto map = read_csv(dir / "out" / "map.csv");
  ASSERT_EQ(map.size(), 1u);
  const std::string outcome = map[0].at("converged") == "1" ? "converged" : map[0].at("biased") == "1" ? "biased" : "?";
  EXPECT_NE(table.find("| afo | 0 | " + outcome + " |"), std::string::npos) << table;
  EXPECT_FALSE(fs::exists(dir / "out" / "map.png"));
  const auto j = nlohmann::json::parse(read_file(dir / "out" / "manifest.json"));
  const auto files = j["files"].dump();
  EXPECT_NE(files.find("table.md"), std::string::npos) << files;
  if (imr::engine::rendering_available()) {
    EXPECT_TRUE(fs::exists(dir / "out" / "trace_afo_0.png"));
  }
}
