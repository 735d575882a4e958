// Nothing finished is lost: --resume after a crash, kill -9 or Ctrl-C,
// output directories checked before any work, shards merged. Every way of
// computing a study must give the files of one uninterrupted run, byte for
// byte (the manifest's "run" section aside: timings and threads).
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "engine/record_lines.h"
#include "test_studies.h"

namespace {

namespace fs = std::filesystem;
using imr::test::read_file;
using imr::test::run_imrobust;
using imr::test::write_file;

const std::string kSmall = imr::test::small_study();

// Long enough (seconds) that a signal lands in the middle of the run.
const std::string kLong = std::string(R"(
[study]
name = "reliability_long"
[grid]
speed = [-0.3, -0.2, -0.1, -0.05, 0.05, 0.1, 0.2, 0.3]
torque = [-0.75, -0.5, -0.25, -0.1, 0.1, 0.25, 0.5, 0.75]
[mc]
samples = 32
seed = 3
[uncertainty]
Rs = { uniform = 0.1 }
Rr = { uniform = 0.1 }
[run]
duration = 6.0
)") + imr::test::kTwoObservers;
// A record lands about every 1/64 of the run: the signals below arrive one
// or two records in, far from its end on a fast or a loaded machine.
constexpr std::size_t kLongCells = 64;

std::vector<std::string> run_args(const fs::path& study, const fs::path& out, std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {"run", study.string(), "--out", out.string(), "--quiet", "--no-render"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

nlohmann::json manifest_without_run(const fs::path& dir) {
  nlohmann::json j = nlohmann::json::parse(read_file(dir / "manifest.json"));
  j.erase("run");
  return j;
}

void expect_same_files(const fs::path& a, const fs::path& b) {
  for (const char* f : {"map.csv", "samples.csv", "instances.csv"}) {
    ASSERT_TRUE(fs::exists(b / f)) << (b / f);
    EXPECT_EQ(read_file(a / f), read_file(b / f)) << f;
  }
  EXPECT_EQ(manifest_without_run(a).dump(2), manifest_without_run(b).dump(2));
  EXPECT_TRUE(manifest_without_run(b)["complete"].get<bool>());
}

std::size_t record_count(const fs::path& dir) { return imr::test::record_count(dir / "cells.jsonl"); }

// Keeps the header and `keep` records, then half a record: what a crash in
// the middle of a write leaves, and no final files.
void crash_after(const fs::path& dir, std::size_t keep) {
  const std::string text = read_file(dir / "cells.jsonl");
  std::size_t end = 0;
  for (std::size_t k = 0; k <= keep; ++k) end = text.find('\n', end) + 1;
  const std::size_t next = text.find('\n', end);
  write_file(dir / "cells.jsonl", text.substr(0, end) + text.substr(end, (next - end) / 2));
  for (const char* f : {"map.csv", "samples.csv", "instances.csv", "manifest.json"}) fs::remove(dir / f);
}

struct Fixture : ::testing::Test {
  fs::path dir = imr::test::scratch_dir();
  fs::path study = dir / "study.toml";
  void SetUp() override { write_file(study, kSmall); }
  fs::path reference() {
    const auto r = run_imrobust(run_args(study, dir / "ref"));
    EXPECT_EQ(r.status, 0) << r.err;
    return dir / "ref";
  }
};

using Resume = Fixture;
using OutDir = Fixture;
using Shard = Fixture;

TEST_F(Resume, AfterACrashComputesOnlyTheMissingCellsAndGivesTheSameFiles) {
  const fs::path ref = reference();
  const fs::path out = dir / "out";
  ASSERT_EQ(run_imrobust(run_args(study, out)).status, 0);
  EXPECT_EQ(record_count(out), 6u);
  crash_after(out, 2);
  EXPECT_EQ(record_count(out), 2u);
  // Without --resume the unfinished results are not silently replaced.
  const auto refused = run_imrobust(run_args(study, out));
  EXPECT_EQ(refused.status, 2);
  EXPECT_NE(refused.err.find("--resume"), std::string::npos) << refused.err;
  const auto r = run_imrobust(run_args(study, out, {"--resume"}));
  ASSERT_EQ(r.status, 0) << r.err;
  expect_same_files(ref, out);
  EXPECT_EQ(nlohmann::json::parse(read_file(out / "manifest.json"))["run"]["cells_computed"].get<int>(), 4);
  EXPECT_EQ(record_count(out), 6u);
}

TEST_F(Resume, AnotherStudyOrADamagedRecordIsRefused) {
  const fs::path out = dir / "out";
  ASSERT_EQ(run_imrobust(run_args(study, out)).status, 0);
  crash_after(out, 3);
  const auto other = run_imrobust(run_args(study, out, {"--resume", "--set", "mc.seed=8"}));
  EXPECT_EQ(other.status, 2);
  EXPECT_NE(other.err.find("cannot resume"), std::string::npos) << other.err;
  EXPECT_FALSE(fs::exists(out / "map.csv"));
  // Damage before the last line is not a crash: refused, not guessed at.
  std::string text = read_file(out / "cells.jsonl");
  text.insert(text.find('\n') + 5, 1, '#');
  write_file(out / "cells.jsonl", text);
  const auto damaged = run_imrobust(run_args(study, out, {"--resume"}));
  EXPECT_EQ(damaged.status, 2);
  EXPECT_NE(damaged.err.find("damaged record"), std::string::npos) << damaged.err;
}

TEST_F(OutDir, AFileInTheWayOrAnUnwritablePlaceIsRefused) {
  write_file(dir / "file", "mine");
  const auto r = run_imrobust(run_args(study, dir / "file"));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("not a directory"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(dir / "file"), "mine");
  const auto under = run_imrobust(run_args(study, dir / "file" / "sub"));
  EXPECT_EQ(under.status, 2);
  EXPECT_NE(under.err.find("cannot create"), std::string::npos) << under.err;
  // Root writes anywhere a mode bit forbids; /proc refuses everybody.
  const auto proc = run_imrobust(run_args(study, "/proc/imrobust_out"));
  EXPECT_EQ(proc.status, 2) << proc.err;
  if (::geteuid() != 0) {
    fs::create_directories(dir / "ro");
    fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
    const auto ro = run_imrobust(run_args(study, dir / "ro"));
    EXPECT_EQ(ro.status, 2);
    EXPECT_NE(ro.err.find("not writable"), std::string::npos) << ro.err;
    fs::permissions(dir / "ro", fs::perms::owner_all);
    EXPECT_TRUE(fs::is_empty(dir / "ro"));
  }
}

TEST_F(OutDir, AnotherStudysResultsAreKeptUnlessForced) {
  const fs::path out = reference();
  const std::string map = read_file(out / "map.csv");
  const auto r = run_imrobust(run_args(study, out, {"--set", "mc.seed=8"}));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("not this study's"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(out / "map.csv"), map);
  const auto forced = run_imrobust(run_args(study, out, {"--set", "mc.seed=8", "--force"}));
  ASSERT_EQ(forced.status, 0) << forced.err;
  EXPECT_EQ(nlohmann::json::parse(read_file(out / "manifest.json"))["seed"].get<int>(), 8);
}

TEST_F(OutDir, TheSameCompleteStudyIsNotRecomputedByAccident) {
  const fs::path ref = reference();
  const fs::path out = dir / "out";
  ASSERT_EQ(run_imrobust(run_args(study, out)).status, 0);
  // The same command again (the README's first command, twice) succeeds
  // without computing anything: the files are rewritten from the records.
  fs::remove(out / "map.csv");
  const auto again = run_imrobust({"run", study.string(), "--out", out.string(), "--no-render"});
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_NE(again.err.find("complete results"), std::string::npos) << again.err;
  EXPECT_NE(again.err.find("nothing left to compute"), std::string::npos) << again.err;
  const nlohmann::json rerun = nlohmann::json::parse(read_file(out / "manifest.json"))["run"];
  EXPECT_EQ(rerun["cells_computed"].get<int>(), 0);
  EXPECT_EQ(rerun["instance_steps_computed"].get<long long>(), 0);
  EXPECT_EQ(rerun["instance_steps_per_s"].get<double>(), 0.0);
  expect_same_files(ref, out);
  // --resume has nothing to compute and writes the same files again.
  fs::remove(out / "map.csv");
  const auto resumed = run_imrobust(run_args(study, out, {"--resume"}));
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_EQ(nlohmann::json::parse(read_file(out / "manifest.json"))["run"]["cells_computed"].get<int>(), 0);
  expect_same_files(ref, out);
  EXPECT_EQ(run_imrobust(run_args(study, out, {"--force", "--resume"})).status, 2);
  EXPECT_EQ(run_imrobust(run_args(study, out, {"--force"})).status, 0);
  expect_same_files(ref, out);
}

TEST_F(OutDir, ThisStudyFromAnotherBuildIsComputedAgainButNeverResumed) {
  const fs::path ref = reference();
  const fs::path out = dir / "out";
  ASSERT_EQ(run_imrobust(run_args(study, out)).status, 0);
  // What a rebuild leaves: the same resolved study under other build facts.
  nlohmann::json m = nlohmann::json::parse(read_file(out / "manifest.json"));
  m["build"]["flags"] = "-O0 (an older build)";
  imr::test::write_file(out / "manifest.json", m.dump(2) + "\n");
  std::string records = read_file(out / "cells.jsonl");
  const std::size_t eol = records.find('\n');
  nlohmann::json h = nlohmann::json::parse(records.substr(0, eol));
  h["study_id"] = "0123456789abcdef";
  h["identity"]["build"]["flags"] = "-O0 (an older build)";
  h.erase("crc32");
  std::string header = imr::engine::sealed_line(h.dump());
  header.pop_back();
  imr::test::write_file(out / "cells.jsonl", header + records.substr(eol));

  const auto resumed = run_imrobust(run_args(study, out, {"--resume"}));
  EXPECT_EQ(resumed.status, 2);
  EXPECT_NE(resumed.err.find("another build"), std::string::npos) << resumed.err;
  const auto again = run_imrobust({"run", study.string(), "--out", out.string(), "--no-render"});
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_NE(again.err.find("another build; computing them again"), std::string::npos) << again.err;
  EXPECT_GT(nlohmann::json::parse(read_file(out / "manifest.json"))["run"]["cells_computed"].get<int>(), 0);
  expect_same_files(ref, out);
}

std::vector<std::string> shard_dirs(const fs::path& dir, int n) {
  std::vector<std::string> d;
  for (int k = 1; k <= n; ++k) d.push_back((dir / ("shard" + std::to_string(k))).string());
  return d;
}

TEST_F(Shard, MergedShardsGiveTheFilesOfOneRun) {
  const fs::path ref = reference();
  const std::vector<std::string> shards = shard_dirs(dir, 4);  // 6 cells: shards of 2, 2, 1, 1
  for (int k = 1; k <= 4; ++k) {
    const auto r = run_imrobust(run_args(study, shards[std::size_t(k - 1)], {"--shard", std::to_string(k) + "/4"}));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(record_count(shards[std::size_t(k - 1)]), k <= 2 ? 2u : 1u);
    EXPECT_FALSE(fs::exists(fs::path(shards[std::size_t(k - 1)]) / "map.csv"));
  }
  std::vector<std::string> args = {"merge"};
  // Any order of the shard directories.
  args.insert(args.end(), shards.rbegin(), shards.rend());
  args.insert(args.end(), {"--out", (dir / "merged").string(), "--quiet", "--no-render"});
  const auto m = run_imrobust(args);
  ASSERT_EQ(m.status, 0) << m.err;
  expect_same_files(ref, dir / "merged");
}

TEST_F(Shard, MergeRefusesMissingOverlappingUnfinishedOrForeignShards) {
  const std::vector<std::string> shards = shard_dirs(dir, 3);
  for (int k = 1; k <= 3; ++k)
    ASSERT_EQ(run_imrobust(run_args(study, shards[std::size_t(k - 1)], {"--shard", std::to_string(k) + "/3"})).status, 0);
  auto merge = [&](std::vector<std::string> dirs) {
    std::vector<std::string> args = {"merge"};
    args.insert(args.end(), dirs.begin(), dirs.end());
    args.insert(args.end(), {"--out", (dir / "merged").string(), "--quiet", "--no-render"});
    const auto r = run_imrobust(args);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_FALSE(fs::exists(dir / "merged" / "map.csv"));
    return r.err;
  };
  EXPECT_NE(merge({shards[0], shards[1]}).find("shard 3/3 is missing"), std::string::npos);
  fs::copy(shards[1], dir / "copy");
  EXPECT_NE(merge({shards[0], shards[1], (dir / "copy").string(), shards[2]}).find("overlapping"), std::string::npos);
  const fs::path foreign = dir / "foreign";
  ASSERT_EQ(run_imrobust(run_args(study, foreign, {"--shard", "2/3", "--set", "mc.seed=9"})).status, 0);
  EXPECT_NE(merge({shards[0], foreign.string(), shards[2]}).find("different studies"), std::string::npos);
  crash_after(shards[2], 0);
  EXPECT_NE(merge(shards).find("unfinished"), std::string::npos);
  // A shard resumes like a run, and is then accepted.
  ASSERT_EQ(run_imrobust(run_args(study, shards[2], {"--shard", "3/3", "--resume"})).status, 0);
  const auto wrong = run_imrobust(run_args(study, shards[2], {"--shard", "2/3", "--resume"}));
  EXPECT_EQ(wrong.status, 2) << wrong.err;
  EXPECT_EQ(run_imrobust(run_args(study, shards[0], {"--shard", "4/3"})).status, 2);
  std::vector<std::string> args = {"merge"};
  args.insert(args.end(), shards.begin(), shards.end());
  args.insert(args.end(), {"--out", (dir / "merged").string(), "--quiet", "--no-render"});
  EXPECT_EQ(run_imrobust(args).status, 0);
}

// The real binary, a real signal, in the middle of a run of several seconds.
struct LongRun : ::testing::Test {
  fs::path dir = imr::test::scratch_dir();
  fs::path study = dir / "study.toml";
  void SetUp() override { write_file(study, kLong); }

  // Starts a run and waits until `records` cells are durable.
  int start(const fs::path& out, std::size_t records) {
    const int pid = imr::test::spawn_imrobust(run_args(study, out, {"--threads", "2"}), dir / "stdout", dir / "stderr");
    EXPECT_GT(pid, 0);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
    while (record_count(out) < records && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return pid;
  }
};

struct Interrupt : LongRun, ::testing::WithParamInterface<int> {};

TEST_P(Interrupt, StopsKeepsTheFinishedCellsAndTellsHowToResume) {
  const fs::path out = dir / "out";
  const int pid = start(out, 1);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(pid, GetParam()), 0);
  const int status = imr::test::wait_imrobust(pid);
  const double stop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "time to stop after " << sigabbrev_np(GetParam()) << ": " << stop_s << " s\n";
  RecordProperty("stop_seconds", std::to_string(stop_s));
  const std::string err = read_file(dir / "stderr");
  ASSERT_EQ(status, 130) << err;
  const std::size_t kept = record_count(out);
  EXPECT_GE(kept, 1u);
  EXPECT_LT(kept, kLongCells) << "the run finished before the signal; the study is too short";
  // The finished cells are in map.csv too, and the manifest says incomplete.
  EXPECT_FALSE(nlohmann::json::parse(read_file(out / "manifest.json"))["complete"].get<bool>());
  const std::size_t hint = err.find("to finish them run\n  ");
  ASSERT_NE(hint, std::string::npos) << err;
  std::string command = err.substr(hint + 21);
  command = command.substr(0, command.find('\n'));
  EXPECT_NE(command.find("--resume"), std::string::npos) << command;
  // The printed command, as a user would paste it.
  ASSERT_EQ(std::system((command + " 2>" + (dir / "resume.err").string()).c_str()), 0)
      << read_file(dir / "resume.err");
  const auto ref = run_imrobust(run_args(study, dir / "ref"));
  ASSERT_EQ(ref.status, 0) << ref.err;
  expect_same_files(dir / "ref", out);
  EXPECT_EQ(nlohmann::json::parse(read_file(out / "manifest.json"))["run"]["cells_computed"].get<std::size_t>(),
            kLongCells - kept);
}

INSTANTIATE_TEST_SUITE_P(Signals, Interrupt, ::testing::Values(SIGINT, SIGTERM),
                         [](const ::testing::TestParamInfo<int>& i) { return std::string(sigabbrev_np(i.param)); });

TEST_F(LongRun, KillNineLosesNoFinishedCell) {
  const fs::path out = dir / "out";
  const int pid = start(out, 2);
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  EXPECT_EQ(imr::test::wait_imrobust(pid), -SIGKILL);
  const std::size_t kept = record_count(out);
  EXPECT_GE(kept, 2u);
  const auto r = run_imrobust(run_args(study, out, {"--resume"}));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(read_file(out / "manifest.json"))["run"]["cells_computed"].get<std::size_t>(),
            kLongCells - kept);
  const auto ref = run_imrobust(run_args(study, dir / "ref"));
  ASSERT_EQ(ref.status, 0) << ref.err;
  expect_same_files(dir / "ref", out);
}

// Cells stream through batches of bounded size: ten times the cells, the
// same samples and horizon, must not need much more memory (the issue's
// bound is 1.5 times; bench/memory.sh measures the same with /usr/bin/time).
TEST(Memory, TenTimesTheCellsNeedAtMostOneAndAHalfTimesThePeak) {
  const fs::path dir = imr::test::scratch_dir();
  long peak[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    const int n = k == 0 ? 10 : 100;
    std::string speeds;
    for (int i = 0; i < n; ++i) speeds.append(i ? ", " : "").append(std::to_string(-0.5 + double(i) / n));
    const fs::path study = dir / (std::string("s").append(std::to_string(n)).append(".toml"));
    write_file(study, std::string("[study]\nname = \"memory\"\n[grid]\nspeed = [") + speeds +
                          "]\ntorque = [-0.75, -0.5, -0.25, -0.1, 0.1, 0.25, 0.5, 0.75]\n[mc]\nsamples = 8\n"
                          "[uncertainty]\nRs = { uniform = 0.1 }\n[run]\nduration = 0.1\n" +
                          imr::test::kTwoObservers);
    const fs::path out = dir / (std::string("o") + std::to_string(n));
    const int pid = imr::test::spawn_imrobust(run_args(study, out, {"--threads", "2"}), dir / "stdout", dir / "stderr");
    ASSERT_EQ(imr::test::wait_imrobust(pid, &peak[k]), 0) << read_file(dir / "stderr");
    EXPECT_EQ(record_count(out), std::size_t(n) * 8);
  }
  std::cout << "peak RSS: " << peak[0] << " kB at 80 cells, " << peak[1] << " kB at 800 cells\n";
  RecordProperty("peak_rss_kb_80_cells", std::to_string(peak[0]));
  RecordProperty("peak_rss_kb_800_cells", std::to_string(peak[1]));
  EXPECT_LE(double(peak[1]), 1.5 * double(peak[0]));
}

}  // namespace

// simulate sees the first SIGINT/SIGTERM (it ran to the end and exited 0;
// issue 15, item 6): exit 130 within a second, nothing written.
struct SimulateInterrupt : ::testing::TestWithParam<int> {};

TEST_P(SimulateInterrupt, StopsWithNothingWritten) {
  const fs::path dir = imr::test::scratch_dir();
  // One cell, 8 samples of 600 s: tens of seconds of scalar-lane work.
  write_file(dir / "long.toml", "[grid]\nspeed = [0.3]\ntorque = [0.5]\n[mc]\nsamples = 8\n[run]\nduration = 600.0\n"
                                "[output]\ntrace_every = 100000\n");
  const fs::path out = dir / "sim";
  const int pid = imr::test::spawn_imrobust({"simulate", (dir / "long.toml").string(), "--speed", "0.3", "--torque",
                                             "0.5", "--out", out.string(), "--no-render"},
                                            dir / "stdout", dir / "stderr");
  ASSERT_GT(pid, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(pid, GetParam()), 0);
  const int status = imr::test::wait_imrobust(pid);
  const double stop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(status, 130) << read_file(dir / "stderr");
  EXPECT_LT(stop_s, 5.0);
  EXPECT_NE(read_file(dir / "stderr").find("interrupted: nothing written"), std::string::npos);
  EXPECT_FALSE(fs::exists(out));
}

INSTANTIATE_TEST_SUITE_P(Signals, SimulateInterrupt, ::testing::Values(SIGINT, SIGTERM),
                         [](const ::testing::TestParamInfo<int>& i) { return std::string(sigabbrev_np(i.param)); });

// render reads files the engine wrote; damaged ones are bad input with the
// file and line (they crashed it or drew phantom panels; issue 15, item 1).
TEST(RenderInput, DamagedCsvOrManifestIsExitTwoWithFileAndLine) {
  const fs::path dir = imr::test::scratch_dir();
  write_file(dir / "study.toml", "[grid]\nspeed = [0.05, 0.1]\ntorque = [-0.5, 0.5]\n[mc]\nsamples = 1\n[run]\nduration = 0.5\n");
  const fs::path good = dir / "good";
  ASSERT_EQ(run_imrobust({"run", (dir / "study.toml").string(), "--out", good.string(), "--quiet", "--no-render"}).status, 0);
  const std::string map = read_file(good / "map.csv");
  const std::string header = map.substr(0, map.find('\n') + 1);
  const std::string rows = map.substr(header.size());
  const std::string first_row = rows.substr(0, rows.find('\n') + 1);
  struct Case {
    const char* name;
    std::string map_csv;
    bool manifest;
    const char* expect;
  };
  const Case cases[] = {
      {"short_row", header + first_row + first_row + "0.05,-0.5,1\n", true, "map.csv:4: 3 fields"},
      {"long_row", header + first_row + first_row.substr(0, first_row.size() - 1) + ",7\n", true, "map.csv:3:"},
      {"header_only", header, true, "a header and no rows"},
      {"no_manifest", map, false, "manifest.json: missing"},
      // A speed that is not a number sorted the grid with NaN (undefined
      // behaviour in std::sort).
      {"nan_speed", header + first_row + "x" + first_row.substr(first_row.find(',')), true,
       "map.csv:3: speed = 'x' (a finite number expected)"},
      {"no_torque_column", "speed,samples\n0.05,1\n", true, "map.csv:1: no column 'torque'"},
  };
  for (const Case& c : cases) {
    const fs::path d = dir / c.name;
    fs::create_directories(d);
    write_file(d / "map.csv", c.map_csv);
    if (c.manifest) fs::copy_file(good / "manifest.json", d / "manifest.json");
    const auto r = run_imrobust({"render", d.string()});
    EXPECT_EQ(r.status, 2) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_FALSE(fs::exists(d / "map.png")) << c.name;
  }
  fs::create_directories(dir / "bad_json");
  write_file(dir / "bad_json" / "map.csv", map);
  write_file(dir / "bad_json" / "manifest.json", "{\"study\": ");
  const auto r = run_imrobust({"render", (dir / "bad_json").string()});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("manifest.json: not JSON"), std::string::npos) << r.err;
  // A short trace.csv row too.
  fs::create_directories(dir / "trace");
  fs::copy_file(good / "manifest.json", dir / "trace" / "manifest.json");
  write_file(dir / "trace" / "trace.csv", "observer,sample,t,omega\nafo,0,0,0.1\nafo,0\n");
  const auto t = run_imrobust({"render", (dir / "trace").string()});
  EXPECT_EQ(t.status, 2) << t.err;
  EXPECT_NE(t.err.find("trace.csv:3: 2 fields, the header has 4"), std::string::npos) << t.err;
}

// One writer per output directory (issue 15, item 2): while a run writes
// DIR, a second run (--resume or --force), render, merge or linearize into
// DIR is refused at once with exit 2, naming the writer's PID, and the
// first run's records are untouched; the lock goes with the process. The
// writer runs a study of minutes, so it is still writing whatever the
// refusals cost on a loaded machine, and is interrupted, not finished.
TEST_F(LongRun, SecondWriterIsRefusedNamingTheFirst) {
  std::string speeds;
  for (int i = 0; i < 32; ++i) speeds.append(i ? ", " : "").append(std::to_string(-0.3 + 0.6 * i / 31.0));
  std::string minutes = kLong;
  minutes.replace(minutes.find("[-0.3, -0.2, -0.1, -0.05, 0.05, 0.1, 0.2, 0.3]"), 46, "[" + speeds + "]");
  minutes.replace(minutes.find("duration = 6.0"), 14, "duration = 60.0");
  write_file(study, minutes);
  const fs::path out = dir / "out";
  const int pid = start(out, 1);
  const std::string before = read_file(out / "cells.jsonl");
  for (const std::vector<std::string>& extra : {std::vector<std::string>{"--resume"}, std::vector<std::string>{"--force"}}) {
    const auto r = run_imrobust(run_args(study, out, extra));
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("is being written by another imrobust (pid " + std::to_string(pid) + ")"), std::string::npos)
        << r.err;
  }
  const auto rr = run_imrobust({"render", out.string()});
  EXPECT_EQ(rr.status, 2) << rr.err;
  EXPECT_NE(rr.err.find("is being written"), std::string::npos) << rr.err;
  const auto lin = run_imrobust({"linearize", study.string(), "--out", out.string(), "--quiet", "--no-render"});
  EXPECT_EQ(lin.status, 2) << lin.err;
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  ASSERT_EQ(imr::test::wait_imrobust(pid), 130) << "the run finished before the signal; the study is too short";
  // The first run's records are whole and kept: what was durable before the
  // refusals begins the file, every line (the header and each record) is
  // whole JSON, and the lock is gone.
  const std::string after = read_file(out / "cells.jsonl");
  EXPECT_EQ(after.substr(0, before.size()), before);
  ASSERT_EQ(after.back(), '\n');
  std::istringstream lines(after);
  std::size_t count = 0;
  for (std::string line; std::getline(lines, line); ++count)
    EXPECT_TRUE(nlohmann::json::accept(line)) << "line " << count + 1 << ": " << line;
  EXPECT_EQ(count, record_count(out) + 1);
  EXPECT_GE(record_count(out), 1u);
  EXPECT_FALSE(nlohmann::json::parse(read_file(out / "manifest.json"))["complete"].get<bool>());
  const auto forced = run_imrobust(run_args(study, out, {"--force", "--set", "grid.speed=[0.1]", "--set", "run.duration=0.1"}));
  EXPECT_EQ(forced.status, 0) << forced.err;
}

// One output-directory contract for every command (issue 15, item 5):
// simulate and linearize replaced a finished run's manifest.json and
// instances.csv and redrew its maps, and a file as --out was a raw
// filesystem error (exit 1). Now another command's results, or files of
// ours that no manifest claims, are refused with exit 2 and kept, unless
// --force; a command replaces only its own.
TEST(OutputContract, NoCommandWritesOverAnothersResultsUnlessForced) {
  const fs::path dir = imr::test::scratch_dir();
  const fs::path study = dir / "study.toml";
  write_file(study, "[study]\nname = \"contract\"\n[grid]\nspeed = [0.05, 0.1]\ntorque = [-0.5, 0.5]\n[mc]\n"
                    "samples = 2\n[run]\nduration = 0.2\n");
  const fs::path run = dir / "run";
  ASSERT_EQ(run_imrobust(run_args(study, run)).status, 0);
  const std::string manifest = read_file(run / "manifest.json"), instances = read_file(run / "instances.csv");
  const std::vector<std::string> sim = {"simulate", study.string(), "--speed", "0.05", "--torque", "0.5", "--quiet",
                                        "--no-render", "--out"};
  const std::vector<std::string> lin = {"linearize", study.string(), "--quiet", "--no-render", "--out"};
  const auto with = [](std::vector<std::string> a, std::vector<std::string> extra) {
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  for (const auto& cmd : {sim, lin}) {
    const auto r = run_imrobust(with(cmd, {run.string()}));
    EXPECT_EQ(r.status, 2) << cmd[0] << ": " << r.err;
    EXPECT_NE(r.err.find("holds the results of imrobust run of study 'contract'; choose another --out, or --force"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(read_file(run / "manifest.json"), manifest) << cmd[0];
    EXPECT_EQ(read_file(run / "instances.csv"), instances) << cmd[0];
    // A file as --out: exit 2 with the reason, as for run.
    write_file(dir / "a_file", "x");
    const auto f = run_imrobust(with(cmd, {(dir / "a_file").string()}));
    EXPECT_EQ(f.status, 2) << f.err;
    EXPECT_NE(f.err.find("a_file is not a directory"), std::string::npos) << f.err;
    EXPECT_EQ(f.err.find("filesystem error"), std::string::npos) << f.err;
  }
  // A command replaces its own results; run refuses another command's.
  const fs::path s = dir / "sim";
  ASSERT_EQ(run_imrobust(with(sim, {s.string()})).status, 0);
  ASSERT_EQ(run_imrobust(with(sim, {s.string()})).status, 0);
  const auto r = run_imrobust(run_args(study, s));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("holds the results of imrobust simulate"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(s / "trace.csv"));
  // --force replaces them: simulate's files go, the run's come.
  ASSERT_EQ(run_imrobust(run_args(study, s, {"--force"})).status, 0);
  EXPECT_FALSE(fs::exists(s / "trace.csv"));
  EXPECT_EQ(read_file(s / "instances.csv"), instances);
  const auto forced = run_imrobust(with(lin, {run.string(), "--force"}));
  ASSERT_EQ(forced.status, 0) << forced.err;
  EXPECT_FALSE(fs::exists(run / "map.csv"));
  EXPECT_FALSE(fs::exists(run / "cells.jsonl"));
  EXPECT_TRUE(fs::exists(run / "linear_map.csv"));
  // A user's own map.csv or trace.csv, no manifest: kept unless forced.
  for (const auto& [file, cmd] : {std::pair<std::string, std::vector<std::string>>{"map.csv", run_args(study, dir / "mine")},
                                  {"trace.csv", with(sim, {(dir / "mine2").string()})}}) {
    const fs::path d = cmd[0] == "run" ? dir / "mine" : dir / "mine2";
    fs::create_directories(d);
    write_file(d / file, "my own\n");
    const auto u = run_imrobust(cmd);
    EXPECT_EQ(u.status, 2) << u.err;
    EXPECT_NE(u.err.find("a " + file + " that no manifest.json of imrobust claims"), std::string::npos) << u.err;
    EXPECT_EQ(read_file(d / file), "my own\n");
  }
  // The default directories: linearize's beside run's, not in it.
  ASSERT_EQ(std::system(("cd " + dir.string() + " && " + IMROBUST_EXE + " run study.toml --quiet --no-render && " +
                         IMROBUST_EXE + " linearize study.toml --quiet --no-render")
                            .c_str()),
            0);
  EXPECT_EQ(nlohmann::json::parse(read_file(dir / "out/contract/manifest.json"))["command"], "run");
  EXPECT_EQ(nlohmann::json::parse(read_file(dir / "out/contract/linear/manifest.json"))["command"], "linearize");
}

// A full disk while the final files are written (issue 15, item 8) left
// ".instances.N.tmpPID" scratch files that outlived a later successful
// run, simulate left empty ".tmp" files, and the message lacked errno's
// reason. A per-file size limit (ulimit -f, with SIGXFSZ ignored, so a
// write fails with EFBIG as on a full disk) stands in for the disk.
namespace {

std::string number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", x);
  return buf;
}

std::vector<std::string> scratch_left(const fs::path& dir) {
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.find(".tmp") != std::string::npos || n.rfind(".imrobust-probe", 0) == 0) left.push_back(n);
  }
  return left;
}

int run_limited(const std::vector<std::string>& args, long limit_kb, const fs::path& err) {
  std::string cmd = "trap '' XFSZ; ulimit -f " + std::to_string(limit_kb) + "; exec '" + std::string(IMROBUST_EXE) + "'";
  for (const std::string& a : args) cmd += " '" + a + "'";
  const std::string line = "bash -c \"" + cmd + "\" 2>'" + err.string() + "'";
  const int status = std::system(line.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST(FullDisk, ScratchFilesGoAndTheErrorSaysWhy) {
  const fs::path dir = imr::test::scratch_dir();
  const fs::path study = dir / "study.toml";
  write_file(study, kSmall);
  const fs::path ref = dir / "ref", out = dir / "out";
  ASSERT_EQ(run_imrobust(run_args(study, ref)).status, 0);
  // The records complete, the final files gone: the next run writes them
  // from the records, and instances.csv is the largest of them.
  fs::copy(ref, out);
  for (const char* f : {"map.csv", "observers.csv", "samples.csv", "instances.csv", "manifest.json"}) fs::remove(out / f);
  const std::uintmax_t instances = fs::file_size(ref / "instances.csv");
  const long limit_kb = long(instances / 1024) - 2;  // above each per-observer part, below the whole
  ASSERT_GT(limit_kb, long(fs::file_size(ref / "map.csv") / 1024) + 1);
  ASSERT_GT(limit_kb, long(fs::file_size(ref / "manifest.json") / 1024) + 1);
  // Leftovers of a process killed while writing: removed by the next writer.
  write_file(out / ".instances.0.tmp99999", "stale");
  write_file(out / "map.png.tmp.99999", "stale");
  const int status = run_limited({"run", study.string(), "--out", out.string(), "--quiet", "--no-render"}, limit_kb,
                                 dir / "err");
  const std::string err = read_file(dir / "err");
  EXPECT_EQ(status, 1) << err;
  EXPECT_NE(err.find("File too large"), std::string::npos) << err;
  EXPECT_EQ(scratch_left(out), std::vector<std::string>{}) << err;
  EXPECT_FALSE(fs::exists(out / "instances.csv"));
  // The disk has room again: the same command writes the reference's files.
  ASSERT_EQ(run_imrobust(run_args(study, out)).status, 0);
  expect_same_files(ref, out);
  EXPECT_EQ(scratch_left(out), std::vector<std::string>{});
  // simulate: trace.csv beyond the limit.
  const fs::path sim = dir / "sim";
  const int s = run_limited({"simulate", study.string(), "--speed", "0.3", "--torque", "0.5", "--out", sim.string(),
                             "--quiet", "--no-render"},
                            4, dir / "sim_err");
  EXPECT_EQ(s, 1) << read_file(dir / "sim_err");
  EXPECT_NE(read_file(dir / "sim_err").find("trace.csv.tmp"), std::string::npos) << read_file(dir / "sim_err");
  EXPECT_NE(read_file(dir / "sim_err").find("File too large"), std::string::npos) << read_file(dir / "sim_err");
  EXPECT_EQ(scratch_left(sim), std::vector<std::string>{});
}

// Absurd but finite inputs (issue 15, item 9): a drive that works nowhere
// (here Rs = 10 p.u., the edge of the validated range) wrote NaN maps with
// exit 0; an unknown command said "A subcommand is required".
TEST(AbsurdInput, ADriveThatWorksNowhereIsExitOneWithoutMaps) {
  const fs::path dir = imr::test::scratch_dir();
  write_file(dir / "study.toml", kSmall);
  const fs::path out = dir / "out";
  const auto r = run_imrobust({"run", (dir / "study.toml").string(), "--out", out.string(), "--quiet", "--set",
                               "machine.Rs=10.0"});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("the drive worked nowhere"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(out / "map.csv"));  // what was computed is kept
  EXPECT_FALSE(fs::exists(out / "map.png"));
  // The same study with the paper's Rs draws its maps.
  const auto ok = run_imrobust(run_args(dir / "study.toml", dir / "ok"));
  EXPECT_EQ(ok.status, 0) << ok.err;
}

TEST(AbsurdInput, AnUnknownCommandIsNamed) {
  const auto r = run_imrobust({"frobnicate", "x"});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("unknown command 'frobnicate'; the commands are run merge validate simulate linearize tolerance compare tune render"),
            std::string::npos)
      << r.err;
}

// merge ignored the first SIGINT/SIGTERM (issue 15, the signals): it now
// stops with exit 130 and leaves none of the final files, so that the same
// merge simply starts again. The signal lands once map.csv is written,
// while instances.csv is assembled.
TEST(MergeInterrupt, StopsLeavingNoOrphansAndTheSameMergeThenWorks) {
  const fs::path dir = imr::test::scratch_dir();
  std::string speeds, torques;
  for (int i = 0; i < 50; ++i) speeds += (i ? ", " : "") + number(-0.5 + 0.02 * i);
  for (int i = 0; i < 40; ++i) torques += (i ? ", " : "") + number(-0.78 + 0.04 * i);
  write_file(dir / "study.toml", "[study]\nname = \"merge_long\"\n[grid]\nspeed = [" + speeds + "]\ntorque = [" +
                                     torques + "]\n[mc]\nsamples = 32\n[uncertainty]\nRs = { uniform = 0.1 }\n"
                                     "[run]\nduration = 0.02\n" + imr::test::kTwoObservers);
  std::vector<std::string> merge = {"merge"};
  for (int k = 1; k <= 2; ++k) {
    const fs::path shard = dir / ("shard" + std::to_string(k));
    ASSERT_EQ(run_imrobust(run_args(dir / "study.toml", shard, {"--shard", std::to_string(k) + "/2"})).status, 0);
    merge.push_back(shard.string());
  }
  const fs::path out = dir / "merged";
  merge.insert(merge.end(), {"--out", out.string(), "--quiet", "--no-render"});
  const int pid = imr::test::spawn_imrobust(merge, dir / "stdout", dir / "stderr");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(out / "map.csv") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  const int status = imr::test::wait_imrobust(pid);
  const std::string err = read_file(dir / "stderr");
  ASSERT_EQ(status, 130) << "the merge finished before the signal: " << err;
  EXPECT_NE(err.find("the same merge starts again"), std::string::npos) << err;
  for (const char* f : {"map.csv", "observers.csv", "samples.csv", "instances.csv", "manifest.json"})
    EXPECT_FALSE(fs::exists(out / f)) << f;
  EXPECT_EQ(scratch_left(out), std::vector<std::string>{});
  const auto again = run_imrobust(merge);
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_TRUE(nlohmann::json::parse(read_file(out / "manifest.json"))["complete"].get<bool>());
}
