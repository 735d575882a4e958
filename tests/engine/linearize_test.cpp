// imrobust linearize, end to end through the command line: the classical
// AFO's linear map, determinism across thread counts, a bad study refused,
// and agreement with the nonlinear Monte Carlo (imrobust run) where the
// linear map is clear.
#include <gtest/gtest.h>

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
    if (!regen) EXPECT_EQ(cls, "stable") << w << " " << T;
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
