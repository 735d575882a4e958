// Every output file is byte-identical for any thread count and any lane
// width of the same precision (the manifest's "run" and "build" sections
// record threads, timings and the width, and are the only difference).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "test_studies.h"

namespace {

namespace fs = std::filesystem;
using imr::test::read_file;
using imr::test::run_imrobust;
using imr::test::read_csv;

const std::string kStudy = imr::test::small_study();

fs::path run_into(const fs::path& dir, const std::string& name, const std::vector<std::string>& extra) {
  const fs::path out = dir / name;
  std::vector<std::string> args = {"run", (dir / "study.toml").string(), "--out", out.string(), "--quiet", "--no-render"};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto r = run_imrobust(args);
  EXPECT_EQ(r.status, 0) << r.err;
  return out;
}

void expect_same_files(const fs::path& a, const fs::path& b) {
  for (const char* f : {"map.csv", "samples.csv", "instances.csv"}) {
    const std::string x = read_file(a / f), y = read_file(b / f);
    EXPECT_FALSE(x.empty()) << f;
    EXPECT_TRUE(x == y) << f << " differs between " << a << " and " << b;
  }
  EXPECT_EQ(imr::test::manifest_of_results(a), imr::test::manifest_of_results(b));
}

TEST(Determinism, ThreadsOneAndTwoGiveIdenticalFiles) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml", kStudy);
  expect_same_files(run_into(dir, "t1", {"--threads", "1"}), run_into(dir, "t2", {"--threads", "2"}));
}

TEST(Determinism, DoubleLaneWidthsGiveIdenticalFiles) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml", kStudy);
  const fs::path w16 = run_into(dir, "w16", {"--set", "run.lanes=16"});
  expect_same_files(w16, run_into(dir, "w8", {"--set", "run.lanes=8", "--threads", "2"}));
  expect_same_files(w16, run_into(dir, "w1", {"--set", "run.lanes=1", "--threads", "2"}));
}

TEST(Determinism, FloatLaneWidthsGiveIdenticalFiles) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml", kStudy);
  expect_same_files(run_into(dir, "f32", {"--set", "run.precision=\"float\"", "--set", "run.lanes=32"}),
                    run_into(dir, "f16", {"--set", "run.precision=\"float\"", "--set", "run.lanes=16"}));
}

// The manifest's lane use: an instance is live until the sample it diverged
// at (instances.csv's decided_at), and the lanes run are those of whole
// blocks to their last sample. With one lane per block each block is one
// instance, stopped at the first multiple of 32 samples after it diverged.
TEST(Determinism, LiveLaneStepsAreTheInstancesBeforeTheyDiverged) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml", kStudy);
  const fs::path w1 = run_into(dir, "w1", {"--set", "run.lanes=1"});
  const fs::path w8 = run_into(dir, "w8", {"--set", "run.lanes=8"});
  const nlohmann::json m = nlohmann::json::parse(read_file(w1 / "manifest.json"));
  const long long steps = m["horizon"]["steps"].get<long long>();
  const double samples_per_s = m["horizon"]["steps"].get<double>() / m["horizon"]["duration_s"].get<double>();
  long long live = 0, run_one_lane = 0, diverged = 0;
  for (const auto& r : read_csv(w1 / "instances.csv")) {
    long long n = steps, ran = steps;
    if (r.at("outcome") == "diverged" && r.at("decided_at") != "") {
      const long long k = std::llround(std::stod(r.at("decided_at")) * samples_per_s);
      if (k < steps) {
        n = k + 1;
        ran = std::min(steps, (k / 32 + 1) * 32);
        ++diverged;
      }
    }
    live += n;
    run_one_lane += ran;
  }
  ASSERT_GT(diverged, 0) << "the study must have diverging instances";
  const long long run8 = nlohmann::json::parse(read_file(w8 / "manifest.json"))["run"]["lane_steps"].get<long long>();
  EXPECT_EQ(m["run"]["lane_steps"].get<long long>(), run_one_lane);
  EXPECT_NEAR(m["run"]["live_lane_fraction"].get<double>(), double(live) / double(run_one_lane), 1e-12);
  // Eight lanes: every block runs 8 lanes; the same instances are live.
  EXPECT_EQ(run8 % 8, 0);
  EXPECT_GT(run8, live);
  EXPECT_NEAR(nlohmann::json::parse(read_file(w8 / "manifest.json"))["run"]["live_lane_fraction"].get<double>(),
              double(live) / double(run8), 1e-12);
}

}  // namespace

// Lane compaction (engine/run_blocks.h): at a cell where most machines
// diverge early, the frozen lanes are released and the live instances
// packed into fewer blocks, so the lanes run are far fewer than if every
// block of 8 ran to its last live lane, yet every file is that of one lane
// per block. Bounds from instances.csv's divergence times alone: every 256
// samples the job holds its unfinished instances in ceil(held / 8) blocks.
TEST(Determinism, FrozenLanesAreReleasedAndLiveOnesPacked) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml", R"(
[study]
name = "compaction"
[grid]
speed = [0.14]
torque = [-0.85]
[mc]
samples = 64
seed = 1
[uncertainty]
Rs = { uniform = 0.1 }
Rr = { uniform = 0.1 }
Lm = { uniform = 0.03 }
[run]
duration = 1.0
[[observers]]
label = "afo_classical"
kind = "afo"
k_c = 0.0
[output]
instances = true
)");
  const fs::path w8 = run_into(dir, "w8", {"--set", "run.lanes=8"});
  expect_same_files(w8, run_into(dir, "w1", {"--set", "run.lanes=1"}));
  const nlohmann::json m = nlohmann::json::parse(read_file(w8 / "manifest.json"));
  const long long steps = m["horizon"]["steps"].get<long long>();
  const double samples_per_s = m["horizon"]["steps"].get<double>() / m["horizon"]["duration_s"].get<double>();
  // Each instance's last sample + 1 (the horizon if it never froze), in sample order.
  std::vector<long long> end;
  long long sensored_end = steps;
  for (const auto& r : read_csv(w8 / "instances.csv")) {
    long long e = steps;
    if (r.at("outcome") == "diverged" && r.at("decided_at") != "")
      e = std::min(steps, std::llround(std::stod(r.at("decided_at")) * samples_per_s) + 1);
    if (r.at("observer") == "sensored")
      sensored_end = e;
    else
      end.push_back(e);
  }
  ASSERT_EQ(end.size(), 64u);
  long long live = 0, per_slot = 0, packed_bound = 0, frozen_early = 0;
  for (std::size_t b = 0; b < 64; b += 8) {
    long long last = 0;
    for (std::size_t l = b; l < b + 8; ++l) last = std::max(last, end[l]);
    per_slot += 8 * std::min(steps, (last + 31) / 32 * 32);  // a block stops 32-aligned once all froze
  }
  for (long long e : end) {
    live += e;
    frozen_early += e < steps / 2;
  }
  for (long long first = 0; first < steps; first += 256) {
    long long held = 0;
    for (long long e : end) held += e > first;
    packed_bound += 8 * ((held + 7) / 8) * std::min<long long>(256, steps - first);
  }
  ASSERT_GE(frozen_early, 16) << "the cell must lose many machines early";
  ASSERT_LT(packed_bound, per_slot * 9 / 10) << "the bound must be able to tell packing from none";
  // The sensored run is a block of its own.
  const long long sensored = 8 * std::min(steps, (sensored_end + 31) / 32 * 32);
  const long long lanes_run = m["run"]["lane_steps"].get<long long>();
  EXPECT_LE(lanes_run, packed_bound + sensored);
  EXPECT_GE(lanes_run, live + sensored_end);
  EXPECT_NEAR(m["run"]["live_lane_fraction"].get<double>(), double(live + sensored_end) / double(lanes_run), 1e-12);
}
