// Running the imrobust executable from tests: exit status, stderr, and a
// scratch directory per test.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace imr::test {

struct CommandResult {
  int status = -1;
  std::string out, err;
};

// Runs IMROBUST_EXE with the arguments (each shell-quoted).
CommandResult run_imrobust(const std::vector<std::string>& args);

// Starts IMROBUST_EXE in the background with stdout and stderr to files;
// returns its pid. wait_imrobust gives its exit status (-signal if killed)
// and, if asked, its peak resident memory (the kernel's ru_maxrss).
int spawn_imrobust(const std::vector<std::string>& args, const std::filesystem::path& out,
                   const std::filesystem::path& err);
int wait_imrobust(int pid, long* max_rss_kb = nullptr);

// A fresh empty directory under the system temp dir, named after the test.
std::filesystem::path scratch_dir();

void write_file(const std::filesystem::path& p, const std::string& text);
std::string read_file(const std::filesystem::path& p);

// Records in a records file (`cells.jsonl`, `linear.jsonl`), less its header;
// a torn last line (no newline) does not count.
std::size_t record_count(const std::filesystem::path& file);
// Cuts a records file to its header and its first `records` records (as
// if the rest had never been computed).
void keep_records(const std::filesystem::path& file, std::size_t records);

// DIR/manifest.json without what may differ between two runs of the same
// results: the "run" section (threads, timings), the lane width and the
// --set strings (the files do not depend on them).
nlohmann::json manifest_of_results(const std::filesystem::path& dir);

// A CSV file the engine wrote, one map per row from the header's columns.
using CsvRow = std::map<std::string, std::string>;
std::vector<CsvRow> read_csv(const std::filesystem::path& p);

}  // namespace imr::test
