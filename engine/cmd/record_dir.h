// What run and linearize share around their records (engine/cmd/commands.cpp):
// the output directory checked against the records before any work
// (resume, rewrite from complete records, another study or build refused or
// computed again, damaged records refused or dropped), --shard's parsing,
// and the resume command printed after an interrupt.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/cmd/commands.h"
#include "engine/records.h"

namespace imr::engine {

// Bad usage or a directory we must not write into: exit 2, nothing written.
struct Refusal : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// What an output directory holds, looked at before any work.
struct DirState {
  bool records = false;     // the records file of this study and shard
  std::uint64_t keep = 0;   // its size without a torn last line
  std::vector<char> has;    // per item (cell or task): recorded
  std::size_t recorded() const;
};

// A command whose results are records: run (cells.jsonl) or linearize
// (linear.jsonl).
struct RecordedCommand {
  std::string command;             // "run", "linearize": the manifest's "command"
  std::string records_file;        // in the output directory
  std::vector<std::string> files;  // the final files besides manifest.json
  RecordKey key;                   // the study's id and its number of items
  // The records file read (every record checked): per item, recorded; its
  // size without a torn last line. Throws DamagedRecords, or
  // std::runtime_error for another study's or build's.
  std::function<std::vector<char>(const std::filesystem::path& file, std::uint64_t* keep)> read;
  // Rewrites the records file without its damaged lines; how many.
  std::function<std::size_t(const std::filesystem::path& file)> drop_damaged;
  // Whether the records are the whole result; unset: every item recorded
  // (a refined run's result leaves cells filled, never recorded).
  std::function<bool(const std::filesystem::path& file)> complete;
};

// Checks DIR against the study (`study`: its resolved keys) and shard,
// creates it and proves it writable; clears it when forced. Throws Refusal
// when it may not be used.
DirState prepare_out_dir(const std::filesystem::path& dir, const RecordedCommand& cmd, const nlohmann::json& study,
                         const Shard& shard, bool resume, bool force, bool drop_damaged, bool quiet);

std::filesystem::path default_dir(const std::string& out, const std::filesystem::path& fallback);
// merge's output directory (`--out`, else `fallback`): not one of the
// shards, locked, and checked against the merged study's records as a run
// without --resume would check it. Throws Refusal.
std::filesystem::path claim_merge_dir(const MergeArgs& a, const std::filesystem::path& fallback,
                                      const RecordedCommand& cmd, const nlohmann::json& study);
std::optional<Shard> parse_shard(const std::string& text);
std::string shell_quote(const std::string& s);
// The command line as typed, without --force and --resume, then --resume;
// quoted for a shell, after `prefix` (mpirun's) if not empty.
std::string resume_command(const std::vector<std::string>& argv, const std::string& prefix);

// merge of linearize's shards (engine/cmd/linearize.cpp): `headers` are the
// shards' (checked by merge: one study, shards 1..N once each), in the order
// of a.dirs. Throws Refusal.
int merge_linearize(const MergeArgs& a, const std::vector<RecordHeader>& headers, const std::atomic<bool>* stop);

}  // namespace imr::engine
