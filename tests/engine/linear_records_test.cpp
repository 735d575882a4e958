// imrobust linearize keeps its finished tasks as run keeps its cells
// (DIR/linear.jsonl): an interrupt or a crash loses none, --resume computes
// only the missing ones, --shard K/N and merge split and join the tasks,
// and every way gives the files of one uninterrupted linearize, byte for
// byte (the manifest's "run" section and Monte Carlo timings aside). A
// record that is not the engine's, or another study's, is refused.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "engine/record_lines.h"

namespace {

namespace fs = std::filesystem;
using imr::test::read_file;
using imr::test::run_imrobust;
using imr::test::write_file;

// Every kind of task: 2 observers x 6 cells with Monte Carlo counts, a
// sweep, a [[linear.tf]] and a [[linear.mismatch]] point set, the headlines.
const std::string kStudy = R"(
[study]
name = "linrec"
[grid]
speed = [-0.1, 0.03, 0.3]
torque = [-0.75, 0.75]
[mc]
samples = 4
seed = 5
[uncertainty]
Rs = { uniform = 0.2 }
[linear]
monte_carlo = true
[linear.headline]
speed_from = 0.3
speed_to = 0.02
speed_step = 0.02
[[observers]]
label = "classical"
k_c = 0.0
[[observers]]
label = "nafo"
kind = "nafo"
k_c = 6.0
[[linear.sweep]]
param = "speed"
values = [-0.5, 0.1, 0.5]
torque = 0.8
[[linear.tf]]
speed = 0.3
torque = -0.75
steps = 5
[[linear.mismatch]]
speed = 0.3
torque = -0.75
params = ["Rs_ratio"]
values = [0.9, 1.1]
)";

// Its task count: 12 map cells, 2 x 3 sweep points, tf points of the paper's
// speed laws (both), 2 x 2 mismatch points, 2 headlines.
constexpr std::size_t kTasks = 12 + 6 + 2 + 4 + 2;

// Seconds of work on 2 threads: a signal lands in the middle.
const std::string kLong = R"(
[study]
name = "linrec_long"
[grid]
speed = [-0.3, -0.2, -0.1, -0.05, 0.05, 0.1, 0.2, 0.3]
torque = [-0.75, -0.25, 0.25, 0.75]
[mc]
samples = 400
seed = 5
[uncertainty]
Rs = { uniform = 0.2 }
Rr = { uniform = 0.1 }
[linear]
monte_carlo = true
[[observers]]
label = "classical"
k_c = 0.0
)";

const std::vector<std::string> kFiles = {"linear_map.csv", "spectra.csv", "adaptation_tf.csv", "estimation_error.csv"};

std::vector<std::string> lin_args(const fs::path& study, const fs::path& out, std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {"linearize", study.string(), "--out", out.string(), "--quiet", "--no-render"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

// The manifest without what differs between two runs of the same results.
nlohmann::json manifest_without_run(const fs::path& dir) {
  nlohmann::json j = nlohmann::json::parse(read_file(dir / "manifest.json"));
  j.erase("run");
  if (j["linear"].contains("monte_carlo")) {
    j["linear"]["monte_carlo"].erase("wall_time_s");
    j["linear"]["monte_carlo"].erase("sample_cells_per_s");
  }
  return j;
}

void expect_same_files(const fs::path& a, const fs::path& b, const std::vector<std::string>& files = kFiles) {
  for (const std::string& f : files) {
    ASSERT_TRUE(fs::exists(a / f)) << (a / f);
    ASSERT_TRUE(fs::exists(b / f)) << (b / f);
    EXPECT_EQ(read_file(a / f), read_file(b / f)) << f;
  }
  EXPECT_EQ(manifest_without_run(a).dump(2), manifest_without_run(b).dump(2));
  EXPECT_TRUE(manifest_without_run(b)["complete"].get<bool>());
}

std::size_t tasks_computed(const fs::path& dir) {
  return nlohmann::json::parse(read_file(dir / "manifest.json"))["run"]["tasks_computed"].get<std::size_t>();
}

std::vector<std::string> lines_of(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::size_t record_count(const fs::path& dir) { return imr::test::record_count(dir / "linear.jsonl"); }

void write_lines(const fs::path& file, const std::vector<std::string>& lines, const std::string& tail = "") {
  std::string text;
  for (const std::string& l : lines) text += l + "\n";
  write_file(file, text + tail);
}

// What a crash leaves: the header, `keep` records, half of the next one,
// and no final files.
void crash_after(const fs::path& dir, std::size_t keep) {
  std::vector<std::string> lines = lines_of(dir / "linear.jsonl");
  const std::string torn = lines.at(keep + 1).substr(0, lines[keep + 1].size() / 2);
  lines.resize(keep + 1);
  write_lines(dir / "linear.jsonl", lines, torn);
  for (const std::string& f : kFiles) fs::remove(dir / f);
  fs::remove(dir / "manifest.json");
}

// A record's JSON with its seal taken off, and sealed again.
std::string reseal(const std::string& line) {
  const std::size_t seal = line.rfind(",\"crc32\":\"");
  std::string text = line.substr(0, seal) + "}";
  std::string sealed = imr::engine::sealed_line(text);
  return sealed.substr(0, sealed.size() - 1);  // without its newline
}

struct LinearRecords : ::testing::Test {
  fs::path dir = imr::test::scratch_dir();
  fs::path study = dir / "study.toml";
  void SetUp() override { write_file(study, kStudy); }
  fs::path reference() {
    const auto r = run_imrobust(lin_args(study, dir / "ref"));
    EXPECT_EQ(r.status, 0) << r.err;
    return dir / "ref";
  }
};

TEST_F(LinearRecords, EveryTaskIsOneSealedRecordAndTheFilesComeFromThem) {
  const fs::path ref = reference();
  EXPECT_EQ(record_count(ref), kTasks);
  EXPECT_EQ(tasks_computed(ref), kTasks);
  const std::vector<std::string> lines = lines_of(ref / "linear.jsonl");
  const nlohmann::json header = nlohmann::json::parse(imr::engine::unsealed_json(lines[0]));
  EXPECT_EQ(header["command"], "linearize");
  EXPECT_EQ(header["tasks"], kTasks);
  EXPECT_EQ(header["shard"], nlohmann::json::array({1, 1}));
  EXPECT_EQ(header["source"]["text"], kStudy);
  for (std::size_t k = 1; k < lines.size(); ++k) {
    const nlohmann::json j = nlohmann::json::parse(imr::engine::unsealed_json(lines[k]));
    EXPECT_EQ(j["study"], header["study_id"]);
    EXPECT_TRUE(j.contains("task"));
  }
  // The records file is not one of the results the manifest lists.
  const nlohmann::json m = nlohmann::json::parse(read_file(ref / "manifest.json"));
  for (const auto& f : m["files"]) EXPECT_NE(f, "linear.jsonl");
}

TEST_F(LinearRecords, AfterACrashResumeComputesOnlyTheMissingTasksAndGivesTheSameFiles) {
  const fs::path ref = reference();
  const fs::path out = dir / "out";
  ASSERT_EQ(run_imrobust(lin_args(study, out)).status, 0);
  crash_after(out, 10);
  EXPECT_EQ(record_count(out), 10u);
  // Without --resume the unfinished results are not silently replaced.
  const auto refused = run_imrobust(lin_args(study, out));
  EXPECT_EQ(refused.status, 2);
  EXPECT_NE(refused.err.find("--resume"), std::string::npos) << refused.err;
  const auto r = run_imrobust(lin_args(study, out, {"--resume"}));
  ASSERT_EQ(r.status, 0) << r.err;
  expect_same_files(ref, out);
  EXPECT_EQ(tasks_computed(out), kTasks - 10);
  EXPECT_EQ(record_count(out), kTasks);
}

TEST_F(LinearRecords, RunningAgainOverCompleteRecordsRewritesTheSameFiles) {
  const fs::path out = dir / "out";
  ASSERT_EQ(run_imrobust(lin_args(study, out)).status, 0);
  const std::string records = read_file(out / "linear.jsonl");
  for (const std::string& f : kFiles) fs::remove(out / f);
  const auto again = run_imrobust({"linearize", study.string(), "--out", out.string(), "--no-render"});
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_NE(again.err.find("rewriting the files from linear.jsonl"), std::string::npos) << again.err;
  EXPECT_EQ(tasks_computed(out), 0u);
  EXPECT_EQ(read_file(out / "linear.jsonl"), records);
  expect_same_files(reference(), out);
  // --force computes them again.
  ASSERT_EQ(run_imrobust(lin_args(study, out, {"--force"})).status, 0);
  EXPECT_EQ(tasks_computed(out), kTasks);
}

TEST_F(LinearRecords, AnotherStudysRecordsAreRefused) {
  const fs::path out = dir / "out";
  ASSERT_EQ(run_imrobust(lin_args(study, out)).status, 0);
  crash_after(out, 5);
  const auto resumed = run_imrobust(lin_args(study, out, {"--resume", "--set", "mc.seed=8"}));
  EXPECT_EQ(resumed.status, 2);
  EXPECT_NE(resumed.err.find("cannot resume"), std::string::npos) << resumed.err;
  const auto plain = run_imrobust(lin_args(study, out, {"--set", "mc.seed=8"}));
  EXPECT_EQ(plain.status, 2);
  EXPECT_NE(plain.err.find("not this study's"), std::string::npos) << plain.err;
  EXPECT_FALSE(fs::exists(out / "linear_map.csv"));
  EXPECT_EQ(record_count(out), 5u);
  // run's records are not linearize's, nor the other way round.
  const fs::path ran = dir / "ran";
  ASSERT_EQ(run_imrobust({"run", study.string(), "--out", ran.string(), "--quiet", "--no-render", "--set",
                          "run.duration=0.1"})
                .status,
            0);
  const auto theirs = run_imrobust(lin_args(study, ran));
  EXPECT_EQ(theirs.status, 2) << theirs.err;
  EXPECT_NE(theirs.err.find("imrobust run"), std::string::npos) << theirs.err;
}

TEST_F(LinearRecords, AForgedOrDamagedRecordIsRefusedWithFileAndLine) {
  const fs::path out = dir / "out";
  // One thread: the records in task order, the map cells first.
  ASSERT_EQ(run_imrobust(lin_args(study, out, {"--threads", "1"})).status, 0);
  const std::vector<std::string> good = lines_of(out / "linear.jsonl");
  crash_after(out, 8);
  const std::vector<std::string> kept = lines_of(out / "linear.jsonl");
  const auto refused_at = [&](std::vector<std::string> lines, std::size_t at, const std::string& why) {
    write_lines(out / "linear.jsonl", lines);
    const auto r = run_imrobust(lin_args(study, out, {"--resume"}));
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("linear.jsonl:" + std::to_string(at + 1) + ": damaged record"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(why), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out / "linear_map.csv"));
  };
  std::vector<std::string> lines(kept.begin(), kept.begin() + 9);  // header and 8 whole records
  // A map record: a number changed, the seal not recomputed.
  std::size_t map_line = 0;
  for (std::size_t k = 1; k + 1 < lines.size() && !map_line; ++k)  // not the last: that one could be torn
    if (lines[k].find("\"rows\":[\"0.3,") != std::string::npos) map_line = k;
  ASSERT_GT(map_line, 0u) << "no map record of speed 0.3 among the first 7";
  std::vector<std::string> edited = lines;
  const std::size_t at = edited[map_line].find("\"rows\":[\"0.3,") + 9;
  edited[map_line].replace(at, 3, "0.2");
  refused_at(edited, map_line, "checksum mismatch");
  // The same edit with the seal recomputed: the row is not the task's point.
  edited[map_line] = reseal(edited[map_line]);
  refused_at(edited, map_line, "not task");
  // A record of another task index, resealed: its rows are not that task's.
  edited = lines;
  const nlohmann::json j = nlohmann::json::parse(imr::engine::unsealed_json(edited[map_line]));
  const std::size_t task = j["task"].get<std::size_t>();
  const std::string from = "\"task\":" + std::to_string(task) + ",";
  ASSERT_NE(edited[map_line].find(from), std::string::npos) << edited[map_line];
  edited[map_line].replace(edited[map_line].find(from), from.size(),
                           "\"task\":" + std::to_string(task == 0 ? 1 : task - 1) + ",");
  edited[map_line] = reseal(edited[map_line]);
  refused_at(edited, map_line, "not task");
  // Another study's record among this study's.
  edited = lines;
  edited[map_line].replace(edited[map_line].find("\"study\":\"") + 9, 4, "beef");
  edited[map_line] = reseal(edited[map_line]);
  refused_at(edited, map_line, "not a record of this study");
  // --resume --drop-damaged computes the damaged task again: the same files.
  const auto dropped = run_imrobust(lin_args(study, out, {"--resume", "--drop-damaged"}));
  ASSERT_EQ(dropped.status, 0) << dropped.err;
  expect_same_files(reference(), out);
  EXPECT_EQ(tasks_computed(out), kTasks - 7);
  EXPECT_EQ(good.size(), lines_of(out / "linear.jsonl").size());
}

TEST_F(LinearRecords, TwoShardsMergedGiveTheFilesOfOneLinearize) {
  const fs::path ref = reference();
  std::vector<std::string> shards;
  for (int k = 1; k <= 2; ++k) {
    const fs::path s = dir / ("shard" + std::to_string(k));
    const auto r = run_imrobust(lin_args(study, s, {"--shard", std::to_string(k) + "/2"}));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(record_count(s), kTasks / 2);
    EXPECT_FALSE(fs::exists(s / "linear_map.csv"));
    EXPECT_FALSE(fs::exists(s / "manifest.json"));
    shards.push_back(s.string());
  }
  // One shard alone is refused, naming the missing one.
  auto half = run_imrobust({"merge", shards[0], "--out", (dir / "merged").string(), "--quiet", "--no-render"});
  EXPECT_EQ(half.status, 2);
  EXPECT_NE(half.err.find("shard 2/2 is missing"), std::string::npos) << half.err;
  // An unfinished shard is refused; it resumes like a linearize.
  crash_after(shards[1], 3);
  half = run_imrobust({"merge", shards[0], shards[1], "--out", (dir / "merged").string(), "--quiet", "--no-render"});
  EXPECT_EQ(half.status, 2);
  EXPECT_NE(half.err.find("unfinished"), std::string::npos) << half.err;
  ASSERT_EQ(run_imrobust(lin_args(study, shards[1], {"--shard", "2/2", "--resume"})).status, 0);
  // Any order.
  const auto m = run_imrobust({"merge", shards[1], shards[0], "--out", (dir / "merged").string(), "--quiet",
                               "--no-render"});
  ASSERT_EQ(m.status, 0) << m.err;
  expect_same_files(ref, dir / "merged");
  EXPECT_EQ(nlohmann::json::parse(read_file(dir / "merged" / "manifest.json"))["run"]["merged_shards"], 2);
}

TEST_F(LinearRecords, MergeRefusesShardsOfRunAndLinearizeTogether) {
  const fs::path lin = dir / "lin", ran = dir / "ran";
  ASSERT_EQ(run_imrobust(lin_args(study, lin, {"--shard", "1/2"})).status, 0);
  ASSERT_EQ(run_imrobust({"run", study.string(), "--out", ran.string(), "--quiet", "--no-render", "--shard", "2/2",
                          "--set", "run.duration=0.1"})
                .status,
            0);
  const auto m = run_imrobust({"merge", lin.string(), ran.string(), "--out", (dir / "merged").string(), "--quiet",
                               "--no-render"});
  EXPECT_EQ(m.status, 2);
  EXPECT_NE(m.err.find("records of imrobust run"), std::string::npos) << m.err;
  EXPECT_FALSE(fs::exists(dir / "merged" / "manifest.json"));
  // Nor does a linearize shard go into a run shard's directory.
  const auto into = run_imrobust(lin_args(study, ran, {"--shard", "2/2"}));
  EXPECT_EQ(into.status, 2) << into.err;
  EXPECT_NE(into.err.find("records of imrobust run (cells.jsonl)"), std::string::npos) << into.err;
}

// The real binary, a real signal, in the middle of a linearize of seconds.
struct LinearInterrupt : ::testing::TestWithParam<int> {};

TEST_P(LinearInterrupt, KeepsTheFinishedTasksAndTheResumeCommandFinishesThem) {
  const fs::path dir = imr::test::scratch_dir();
  const fs::path study = dir / "study.toml", out = dir / "out";
  write_file(study, kLong);
  const int pid = imr::test::spawn_imrobust(lin_args(study, out, {"--threads", "2"}), dir / "stdout", dir / "stderr");
  ASSERT_GT(pid, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (record_count(out) < 1 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(::kill(pid, GetParam()), 0);
  const int status = imr::test::wait_imrobust(pid);
  const std::string err = read_file(dir / "stderr");
  ASSERT_EQ(status, 130) << err;
  const std::size_t kept = record_count(out);
  EXPECT_GE(kept, 1u);
  EXPECT_LT(kept, 33u) << "the linearize finished before the signal; the study is too short";
  EXPECT_FALSE(nlohmann::json::parse(read_file(out / "manifest.json"))["complete"].get<bool>());
  const std::size_t hint = err.find("to finish them run\n  ");
  ASSERT_NE(hint, std::string::npos) << err;
  std::string command = err.substr(hint + 21);
  command = command.substr(0, command.find('\n'));
  EXPECT_NE(command.find("--resume"), std::string::npos) << command;
  // The printed command, as a user would paste it.
  ASSERT_EQ(std::system((command + " 2>" + (dir / "resume.err").string()).c_str()), 0)
      << read_file(dir / "resume.err");
  const auto ref = run_imrobust(lin_args(study, dir / "ref"));
  ASSERT_EQ(ref.status, 0) << ref.err;
  expect_same_files(dir / "ref", out, {"linear_map.csv"});
  EXPECT_EQ(tasks_computed(out), 33 - kept);
}

INSTANTIATE_TEST_SUITE_P(Signals, LinearInterrupt, ::testing::Values(SIGINT, SIGTERM),
                         [](const ::testing::TestParamInfo<int>& i) { return std::string(sigabbrev_np(i.param)); });

}  // namespace
