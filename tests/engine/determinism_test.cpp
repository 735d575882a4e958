// Every output file is byte-identical for any thread count and any lane
// width of the same precision (the manifest's "run" and "build" sections
// record threads, timings and the width, and are the only difference).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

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
