// The output-directory contract, one for every command that writes results
// (run, merge, simulate, linearize): a directory holds one command's
// results, described by its manifest.json ("command", "study_name", "files").
// Before any work a command refuses (exit 2, nothing written) a file in the
// way, a directory it cannot create or write, another command's results, and
// files it would write that no manifest claims (a user's own map.csv);
// --force replaces them. What a command may replace without --force is its
// own: simulate recomputes its whole; run and linearize keep their records
// (engine/cmd/record_dir.h: resume, rewrite, another study).
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace imr::engine {

// The directory may not be used as asked: exit 2, nothing written.
struct OutDirRefusal : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// What a directory's manifest.json says of the results beside it.
struct DirResults {
  bool manifest = false;          // a manifest.json is there
  std::string problem;            // not empty: it is not an imrobust manifest (why)
  std::string command;            // "run", "simulate", "linearize"
  std::string study_name;
  std::vector<std::string> files;  // the files it lists (names without '/')
};
DirResults read_dir_results(const std::filesystem::path& dir);

// "run" -> "the results of imrobust run of study 'x'" (for messages).
std::string results_text(const DirResults& r);

// Refuses `dir` when it is a file, or holds results of another command than
// `command` (or a manifest that is not imrobust's), or holds any of `writes`
// without a manifest claiming it; unless `force`. Does not create anything.
void check_output_dir(const std::filesystem::path& dir, const std::string& command,
                      const std::vector<std::string>& writes, bool force);

// Creates `dir` (and its parents) and proves it writable; throws
// OutDirRefusal with the reason (errno's text) when it cannot.
void create_writable_dir(const std::filesystem::path& dir);

// Removes the scratch files an earlier process left in `dir` when it was
// killed or its disk filled (".NAME.tmpPID", "NAME.png.tmp.PID", probes);
// called with the directory's lock held, so no live writer owns them.
void remove_stale_scratch(const std::filesystem::path& dir);

// check_output_dir, then, with `force`, removes the results it replaces
// (the files the old manifest lists, and `writes`), then create_writable_dir.
void claim_output_dir(const std::filesystem::path& dir, const std::string& command,
                      const std::vector<std::string>& writes, bool force);

}  // namespace imr::engine
