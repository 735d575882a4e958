// Cell records: the one mechanism behind durable results, --resume, shards,
// merge and MPI. Each finished cell becomes one line of DIR/cells.jsonl
// (appended with one write as the cell finishes, fdatasync within a second
// and before the run reports it kept); the final files are assembled from
// records, in cell order, whatever order they arrived in, so every way of
// computing a study gives the same bytes.
#pragma once

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/output.h"
#include "engine/record_lines.h"
#include "engine/run.h"

namespace imr::engine {

inline constexpr const char* kRecordsFile = "cells.jsonl";
// 2: every line sealed by a CRC-32 (engine/record_lines.h), every record
// naming its study.
inline constexpr int kRecordsVersion = 3;

// What a record is valid for: the resolved study and the build facts. Two
// runs agree on every number iff their identities are equal.
nlohmann::json study_identity(const Study& st);
std::string study_id(const Study& st);  // 16 hex digits of a hash of study_identity
std::string identity_id(const nlohmann::json& identity);  // the same from a manifest's "study" and "build"

// At most one shard per cell of the largest grid a study may have.
inline constexpr int kMaxShards = 1000000;

// A deterministic share of the cells: shard k of n owns cell c iff
// c % n == k - 1 (interleaved, so each shard sees every region of the grid).
struct Shard {
  int k = 1, n = 1;
  bool owns(std::size_t cell) const { return cell % std::size_t(n) == std::size_t(k - 1); }
  std::size_t owned(std::size_t n_cells) const;
  std::string text() const { return std::to_string(k) + "/" + std::to_string(n); }
};

// Where a study came from, so `merge` can load it again without the file.
struct StudySource {
  std::string path;
  std::vector<std::string> sets;
  std::string text;  // the study file's bytes (the built-in text for the default)
};

// The first line of a records file.
struct RecordHeader {
  int version = 0;
  std::string command = "run";  // whose records: run's (cells.jsonl) or linearize's (linear.jsonl)
  std::string id;
  Shard shard;
  std::size_t cells = 0;  // the items recorded, of the whole study: run's cells, linearize's tasks
  StudySource source;
  std::string study_name;
  nlohmann::json study;  // the resolved study, without the build
};
std::string header_line(const Study& st, const StudySource& src, const Shard& shard);
// The header of another command's records of tasks (linearize's): the same
// keys but "cells", plus "command" and "tasks", the number of the study's tasks.
std::string task_header_line(const Study& st, const StudySource& src, const Shard& shard, const std::string& command,
                             std::size_t tasks);

// What every record of the study must look like.
RecordShape record_shape(const Study& st);

// One finished cell as a record line (with its newline).
// `id` is study_id(st), computed once per run: it hashes the whole study.
// A finished cell's map rows (one per observer, with newlines), as its record holds them.
std::vector<std::string> cell_map_rows(const Study& st, const Cell& cell, const std::vector<SampleDraw>& samples,
                                       const CellResults& r);
std::string cell_record(const Study& st, const std::string& id, const Cell& cell, const std::vector<SampleDraw>& samples,
                        const CellResults& r);

// The records of one or more files of one study, indexed by cell: map rows
// are kept (they are small), instance rows are read back from the file when
// the final files are written.
struct RecordSet {
  std::vector<std::filesystem::path> files;
  struct Where {
    int file = -1;
    std::uint64_t offset = 0;
  };
  std::vector<Where> where;                        // per cell; file -1: missing
  std::vector<std::vector<std::string>> map_rows;  // per cell, one per observer
  std::vector<std::vector<std::string>> unstable;  // per cell and observer: '1' per unstable sample it used, else '0'
  std::size_t count = 0;
  bool has(std::size_t cell) const { return where[cell].file >= 0; }
};

// Reads a records file's header; throws std::runtime_error naming the file.
RecordHeader read_header(const std::filesystem::path& file);

// A records file with a damaged line before the last: its checksum, study,
// cell or rows are not as the engine writes them.
struct DamagedRecords : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// What a records file must be: whose (the command), of which study, of how
// many items (cells or tasks, named by `unit` in messages).
struct RecordKey {
  std::string command, study_id;
  std::size_t items = 0;
  std::string unit;
};
// One record line after the header: checked (throws the reason) and used;
// returns false for a second record of an item (the first one is kept).
using RecordUse = std::function<bool(const std::string& line, std::uint64_t offset, const Shard& shard)>;
// Reads a records file of `key` line by line: the header checked (throws
// std::runtime_error naming the file), each further line given to `use`. A
// line that fails is either the last one (torn by a crash: left out) or
// damage, passed to `damaged` with its line number and reason. `good_size`
// receives the size of the complete lines, `good_lines` the header and the
// lines `use` kept. The one reader of run's and linearize's records.
RecordHeader scan_record_lines(const std::filesystem::path& file, const RecordKey& key, const RecordUse& use,
                               const std::function<void(long, const std::string&)>& damaged,
                               std::uint64_t* good_size = nullptr, std::vector<std::string>* good_lines = nullptr);

// Adds a records file of the study to `set`, returns its header and the
// size of its complete lines (a line torn by a crash is left out). Every
// record is checked (check_record) before it is used. Throws DamagedRecords,
// naming the file and line, on a damaged line before the last or a record
// of a cell outside the header's shard; std::runtime_error on a header of
// another study or format. A cell recorded twice keeps its first record.
RecordHeader add_records(RecordSet& set, const std::filesystem::path& file, const RecordShape& shape,
                         std::uint64_t* good_size = nullptr);

// Rewrites `file` (atomically) without its damaged and torn lines, so that
// --resume computes those cells again; returns how many were dropped.
std::size_t drop_damaged_records(const std::filesystem::path& file, const RecordShape& shape);

// The same for any records file of `key`: rewrites it without the lines
// `use` refuses (and the second records of an item).
std::size_t drop_damaged_lines(const std::filesystem::path& file, const RecordKey& key, const RecordUse& use);

// Appends records to DIR/cells.jsonl; safe to call from several threads.
class RecordWriter {
 public:
  // Starts a new file with `header`, or (keep_size > 0) continues an existing
  // one, first cutting a torn last line at keep_size.
  RecordWriter(const std::filesystem::path& file, const std::string& header, std::uint64_t keep_size);
  ~RecordWriter();
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;
  void append(const std::string& line);
  // Every record appended so far on the disk (fdatasync); throws naming the
  // file. Called before anything reports the cells as kept.
  void sync();

 private:
  void sync_locked();
  std::filesystem::path file_;
  int fd_ = -1;
  std::mutex mutex_;
  bool unsynced_ = false;
  std::chrono::steady_clock::time_point last_sync_{};
};

// Writes map.csv, samples.csv, instances.csv (if the study asks) and
// manifest.json from the records (cells without a record are left out, and
// the manifest says complete = false). Returns the manifest.
// With `stop` set (the first SIGINT/SIGTERM) before the manifest, it
// throws Interrupted, first removing the files it wrote unless a manifest
// of the same results is there: no orphaned half of a result.
struct Interrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// The study's instances: every sample of every cell, or adaptive, the
// samples the recorded rows used and their cells' sensored runs (and, for
// sequential sampling alone, every sample of the cells not recorded yet,
// the most they can use).
InstanceCounts study_instances(const Study& st, const RecordSet& set, std::size_t n_cells);

// Per cell, the cell whose rows map.csv gives it: itself when recorded, with
// adaptive.coarse the computed cell it is filled from (engine/refine.h),
// Refinement::kNone when not reached yet; `missing`: the cells still to
// compute before the map is complete (the current level's, when refined).
std::vector<std::size_t> map_sources(const Study& st, const RecordSet& set, std::size_t* missing = nullptr);

nlohmann::json write_results(const std::filesystem::path& dir, const Study& st, const RecordSet& set,
                             const nlohmann::json& run, const std::atomic<bool>* stop = nullptr);

}  // namespace imr::engine
