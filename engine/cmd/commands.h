// The imrobust commands as functions returning the contract's exit status:
// 0 done, 1 failure while running, 2 bad usage or bad study, 130 interrupted.
#pragma once

#include <atomic>
#include <optional>
#include <string>
#include <vector>

namespace imr::engine {

inline constexpr int kExitOk = 0, kExitFailure = 1, kExitBadInput = 2, kExitInterrupted = 130;

struct RunArgs {
  std::string study;  // empty: the built-in default study
  std::string out;    // empty: out/<study name>
  int threads = 0;
  std::vector<std::string> sets;
  bool quiet = false;
  bool render = true;
  bool resume = false;  // continue from DIR/cells.jsonl
  bool force = false;   // replace whatever results DIR holds
  bool drop_damaged = false;  // with resume: drop damaged records, compute their cells again
  std::string shard;    // "K/N": only that share of the cells, records only
  // With --shard and adaptive.coarse: the other shards' directories, whose
  // records give the verdicts between levels (a shared filesystem).
  std::vector<std::string> peers;
  std::vector<std::string> argv;  // the command line as typed, for the resume hint
};
int run_command(const RunArgs& a, const std::atomic<bool>* stop);

// Shards' records -> the files of one run (or of one linearize).
struct MergeArgs {
  std::vector<std::string> dirs;
  std::string out;
  bool force = false;
  bool quiet = false;
  bool render = true;
};
// `stop` (the first SIGINT/SIGTERM): exit 130, none of the final files left.
int merge_command(const MergeArgs& a, const std::atomic<bool>* stop = nullptr);

int validate_command(const std::string& study, const std::vector<std::string>& sets);

struct SimulateArgs {
  std::string study;
  double speed = 0, torque = 0;
  std::optional<int> sample;
  std::string out;  // empty: out/<study name>/simulate
  std::vector<std::string> sets;
  bool quiet = false;
  bool render = true;
  bool force = false;  // replace another command's results in DIR
};
// `stop` (the first SIGINT/SIGTERM): exit 130 with nothing written.
int simulate_command(const SimulateArgs& a, const std::atomic<bool>* stop = nullptr);

// Linearized stability (engine/cmd/linearize.cpp): linear_map.csv over the grid
// for every observer, spectra.csv for [linear.sweep], manifest.json, PNGs;
// every task recorded in DIR/linear.jsonl, resumed and sharded like run.
struct LinearizeArgs {
  std::string study;
  std::string out;  // empty: out/<study name>/linear
  int threads = 0;
  std::vector<std::string> sets;
  bool quiet = false;
  bool render = true;
  bool force = false;  // replace whatever results DIR holds
  bool resume = false;  // continue from DIR/linear.jsonl
  bool drop_damaged = false;  // with resume: drop damaged records, compute their tasks again
  std::string shard;    // "K/N": only that share of the tasks, records only
  std::vector<std::string> argv;  // the command line as typed, for the resume hint
  // imrobust tolerance: the [tolerance] tasks instead of the map (default
  // DIR out/<study name>/tolerance, records DIR/tolerance.jsonl).
  bool tolerance = false;
};
int linearize_command(const LinearizeArgs& a, const std::atomic<bool>* stop);

// Two designs on the same machines (engine/cmd/compare.cpp): one run's two
// observers, or one observer of each of two runs of the same cells, seed
// and samples; compare.csv and manifest.json in `out`.
struct CompareArgs {
  std::vector<std::string> dirs;       // one or two run directories
  std::vector<std::string> observers;  // A B
  std::string out;                     // empty: out/compare_A_B
  bool force = false;
  bool quiet = false;
  bool render = true;  // compare.png
};
int compare_command(const CompareArgs& a);

// [tune]'s keys by NLopt on the linearization (engine/tune.h, engine/cmd/tune.cpp):
// tune.csv, manifest.json and tune_convergence.png in `out` (default
// out/<study name>/tune), then unless `check` is false the Monte Carlo
// check (out/check, a run) and its comparison (out/compare).
struct TuneArgs {
  std::string study;
  std::string out;
  int threads = 0;
  std::vector<std::string> sets;
  bool quiet = false;
  bool render = true;
  bool force = false;
  bool check = true;
};
// `stop` (the first SIGINT/SIGTERM): exit 130, tune.csv holding the evaluations made.
int tune_command(const TuneArgs& a, const std::atomic<bool>* stop);

// Redraws every PNG of a result directory from its CSV files.
int render_command(const std::string& dir);

// Prints the study file's key reference (engine/study_schema.h) on stdout.
int keys_command();

}  // namespace imr::engine
