// The verdicts of studies/README.md's "The paper, figure by figure" table,
// each from the shipped study that redoes the figure or the row, run as a
// user runs it. A verdict the table states and the study no longer gives
// fails here.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli_support.h"

namespace {

namespace fs = std::filesystem;
using imr::test::read_file;
using imr::test::run_imrobust;
using imr::test::read_csv;
using Row = imr::test::CsvRow;

// observer[/sample][@torque] -> outcome of a shipped study's run.
std::map<std::string, Row> run_study(const std::string& name, const std::vector<std::string>& extra = {}) {
  const fs::path dir = imr::test::scratch_dir() / name;
  std::vector<std::string> args = {"run", std::string(IMROBUST_STUDIES) + "/" + name + ".toml", "--out", dir.string(),
                                   "--quiet", "--no-render"};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto r = run_imrobust(args);
  EXPECT_EQ(r.status, 0) << name << ": " << r.err;
  std::map<std::string, Row> out;
  for (const Row& row : read_csv(dir / "instances.csv"))
    out[row.at("observer") + "/" + row.at("sample") + "@" + row.at("torque")] = row;
  return out;
}

std::string outcome(const std::map<std::string, Row>& m, const std::string& key) {
  const auto it = m.find(key);
  if (it == m.end()) {
    ADD_FAILURE() << "no instance " << key;
    return "";
  }
  return it->second.at("outcome");
}

TEST(PaperTable, TableThreeRows) {
  const auto up = run_study("table3_startup");
  EXPECT_EQ(outcome(up, "afo_classical/0@0"), "converged");
  EXPECT_EQ(outcome(up, "afo_robust/0@0"), "converged");
  EXPECT_EQ(outcome(up, "nafo/0@0"), "biased");  // (48)'s structural bias at 1 p.u.
  EXPECT_NEAR(std::stod(up.at("nafo/0@0").at("speed_err_max")), 0.034, 0.002);
  const auto rev = run_study("table3_reversal");
  EXPECT_EQ(outcome(rev, "afo_classical/0@0"), "converged");
  EXPECT_EQ(outcome(rev, "afo_robust/0@0"), "converged");
  EXPECT_EQ(outcome(rev, "nafo/0@0"), "diverged");
  const auto regen = run_study("table3_regenerating");
  EXPECT_EQ(outcome(regen, "afo_classical/0@-0.75"), "diverged");
  EXPECT_EQ(outcome(regen, "afo_robust/0@-0.75"), "converged");
  EXPECT_EQ(outcome(regen, "nafo/0@-0.75"), "biased");
  const auto slow = run_study("table3_slow_reversal");
  EXPECT_EQ(outcome(slow, "afo_classical/0@0.75"), "diverged");
  EXPECT_EQ(outcome(slow, "afo_robust/0@0.75"), "converged");
  EXPECT_EQ(outcome(slow, "nafo/0@0.75"), "diverged");
}

// Fig. 15 as the paper ran it (Rs, Rr stepped in operation) and from standstill.
TEST(PaperTable, ResistanceSteppedAndFromStandstill) {
  const auto step = run_study("table3_resistance");
  EXPECT_EQ(outcome(step, "afo_classical/0@0.5"), "diverged");
  EXPECT_EQ(outcome(step, "afo_classical/1@0.5"), "biased");
  for (const char* o : {"afo_robust", "nafo"})
    for (const char* smp : {"0", "1"}) EXPECT_EQ(outcome(step, std::string(o) + "/" + smp + "@0.5"), "biased") << o << smp;
  const double rs = std::stod(step.at("nafo/0@0.5").at("speed_err_max")), rr = std::stod(step.at("nafo/1@0.5").at("speed_err_max"));
  EXPECT_GT(rs, 0.005);  // the paper: 0.015-0.02
  EXPECT_LT(rs, 0.02);
  EXPECT_NEAR(rr, 0.03, 0.005);  // the paper: about 0.03
  const auto start = run_study("table3_resistance_start");
  EXPECT_EQ(outcome(start, "nafo/0@0.5"), "diverged");
  EXPECT_EQ(outcome(start, "afo_robust/0@0.5"), "biased");
}

TEST(PaperTable, FigureEightAndThirteenB) {
  const auto f8 = run_study("fig8");
  EXPECT_EQ(outcome(f8, "afo_kc0/0@0.7"), "diverged");  // the paper: stable
  for (const char* o : {"afo_kc5", "afo_kc10", "afo_kc15"}) EXPECT_EQ(outcome(f8, std::string(o) + "/0@0.7"), "converged") << o;
  const auto f13 = run_study("fig13b");
  for (const char* t : {"-0.15", "-0.25", "-0.35"}) EXPECT_EQ(outcome(f13, std::string("afo_classical/0@") + t), "converged") << t;
  EXPECT_EQ(outcome(f13, "afo_classical/0@-0.5"), "biased");
  EXPECT_EQ(outcome(f13, "afo_classical/0@-0.75"), "diverged");
}

// The spectra of Figs. 3-6 (estimator analysis): the class at the sweep
// values the table quotes.
std::map<std::string, std::string> spectra_classes(const std::string& name) {
  const fs::path dir = imr::test::scratch_dir() / name;
  const auto r = run_imrobust({"linearize", std::string(IMROBUST_STUDIES) + "/" + name + ".toml", "--out", dir.string(),
                               "--quiet", "--no-render"});
  EXPECT_EQ(r.status, 0) << name << ": " << r.err;
  std::map<std::string, std::string> out;
  for (const Row& row : read_csv(dir / "spectra.csv"))
    out[row.at("observer") + "@" + std::to_string(std::stod(row.at("value")))] = row.at("class");
  return out;
}
std::string cls(const std::map<std::string, std::string>& m, const std::string& obs, double v) {
  const auto it = m.find(obs + "@" + std::to_string(v));
  if (it == m.end()) {
    ADD_FAILURE() << "no spectrum " << obs << " at " << v;
    return "";
  }
  return it->second;
}

TEST(PaperTable, FiguresThreeToSixSpectra) {
  const auto f3 = spectra_classes("fig3");
  EXPECT_EQ(cls(f3, "fig3a", -0.3), "unstable");
  EXPECT_EQ(cls(f3, "fig3a", 0.3), "stable");
  EXPECT_EQ(cls(f3, "fig3a", -0.7), "stable");
  EXPECT_EQ(cls(f3, "fig3b", 0.4), "unstable");
  EXPECT_EQ(cls(f3, "fig3b", 0.8), "no_equilibrium");
  const auto f4 = spectra_classes("fig4");
  EXPECT_EQ(cls(f4, "fig4a", 0.4), "stable");
  EXPECT_EQ(cls(f4, "fig4a", -0.3), "unstable");
  EXPECT_EQ(cls(f4, "fig4b", 0.8), "no_equilibrium");
  const auto f5 = spectra_classes("fig5");
  EXPECT_EQ(cls(f5, "fig5a", 0.5), "stable");
  EXPECT_EQ(cls(f5, "fig5a", 2.0), "unstable");
  EXPECT_EQ(cls(f5, "fig5b", 0.5), "stable");
  const auto f6 = spectra_classes("fig6");
  EXPECT_EQ(cls(f6, "fig6a", 0.5), "unstable");
  EXPECT_EQ(cls(f6, "fig6a", 5.0), "stable");
  EXPECT_EQ(cls(f6, "fig6b", 0.4), "stable");
  EXPECT_EQ(cls(f6, "fig6b", 1.0), "unstable");
}

}  // namespace
