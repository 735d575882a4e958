#include "engine/records.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <stdexcept>

#include "engine/durable.h"
#include "engine/map.h"
#include "engine/output.h"
#include "engine/record_lines.h"

namespace imr::engine {

namespace fs = std::filesystem;
using nlohmann::json;

nlohmann::json study_identity(const Study& st) { return {{"study", st.resolved}, {"build", build_info(st)}}; }

std::string study_id(const Study& st) { return identity_id(study_identity(st)); }

std::string identity_id(const nlohmann::json& identity) { return hash_hex(identity.dump()); }

std::size_t Shard::owned(std::size_t n_cells) const {
  std::size_t count = 0;
  for (std::size_t c = 0; c < n_cells; ++c) count += owns(c);
  return count;
}

std::string header_line(const Study& st, const StudySource& src, const Shard& shard) {
  json j;
  j["imrobust_records"] = kRecordsVersion;
  j["study_id"] = study_id(st);
  j["study_name"] = st.name;
  j["shard"] = {shard.k, shard.n};
  j["cells"] = st.grid_speed.size() * st.grid_torque.size();
  j["source"] = {{"path", src.path}, {"sets", src.sets}, {"text", src.text}};
  j["identity"] = study_identity(st);
  return sealed_line(j.dump());
}

std::string task_header_line(const Study& st, const StudySource& src, const Shard& shard, const std::string& command,
                             std::size_t tasks) {
  json j;
  j["imrobust_records"] = kRecordsVersion;
  j["command"] = command;
  j["study_id"] = study_id(st);
  j["study_name"] = st.name;
  j["shard"] = {shard.k, shard.n};
  j["tasks"] = tasks;
  j["source"] = {{"path", src.path}, {"sets", src.sets}, {"text", src.text}};
  j["identity"] = study_identity(st);
  return sealed_line(j.dump());
}

RecordShape record_shape(const Study& st) {
  RecordShape shape;
  shape.study_id = study_id(st);
  for (const Cell& c : make_cells(st)) {
    shape.speed_text.push_back(number_text(c.speed_given));
    shape.torque_text.push_back(number_text(c.torque));
  }
  shape.cells = shape.speed_text.size();
  for (const ObserverChoice& o : st.observers) shape.labels.push_back(o.label);
  shape.samples = st.samples;
  shape.sequential = st.adaptive.sequential;
  shape.round = st.adaptive.round;
  shape.levels = st.adaptive.levels;
  shape.instances = st.write_instances;
  return shape;
}

std::vector<std::string> cell_map_rows(const Study& st, const Cell& cell, const std::vector<SampleDraw>& samples,
                                       const CellResults& r) {
  std::vector<std::string> rows;
  for (const CellSummary& s : summarize_cell(st, cell, samples, r)) rows.push_back(map_row(s));
  return rows;
}

std::string cell_record(const Study& st, const std::string& id, const Cell& cell, const std::vector<SampleDraw>& samples,
                        const CellResults& r) {
  json j;
  j["cell"] = r.cell;
  j["study"] = id;
  j["map"] = cell_map_rows(st, cell, samples, r);
  // Per observer, which of its samples were unstable ('1') or not ('0'):
  // observers.csv's intervals count them per machine.
  json unstable = json::array();
  for (std::size_t o = 0; o < st.observers.size(); ++o) {
    std::string flags;
    const int used = samples_used(st, r, o);
    for (int s = 0; s < used; ++s)
      flags += is_unstable(r.sensorless[o * std::size_t(st.samples) + std::size_t(s)].m.outcome) ? '1' : '0';
    unstable.push_back(std::move(flags));
  }
  j["unstable"] = std::move(unstable);
  if (st.write_instances) {
    json rows = json::array();
    const std::size_t n_samples = std::size_t(st.samples);
    for (std::size_t o = 0; o < st.observers.size(); ++o) {
      const std::size_t used = std::size_t(samples_used(st, r, o));
      for (std::size_t s = 0; s < n_samples; ++s)
        rows.push_back(s < used ? instance_row(st, st.observers[o].label, cell, r.cell, std::to_string(s),
                                               r.sensorless[o * n_samples + s])
                                : std::string());
    }
    j["instances"] = std::move(rows);
    j["sensored"] = instance_row(st, "sensored", cell, r.cell, "nominal", r.sensored);
  }
  return sealed_line(j.dump());
}

namespace {

RecordHeader parse_header(const fs::path& file, const std::string& line) {
  RecordHeader h;
  try {
    const int version = json::parse(line).at("imrobust_records").get<int>();
    if (version != 1 && version != kRecordsVersion)
      throw std::runtime_error("records format " + std::to_string(version) + ", this imrobust reads " +
                               std::to_string(kRecordsVersion));
    // Format 1 (no checksums) is still read far enough to be recognised as
    // an earlier build's results, which are computed again, never resumed.
    const json j = json::parse(version == 1 ? line : unsealed_json(line));
    h.version = version;
    h.id = j.at("study_id").get<std::string>();
    h.study_name = j.at("study_name").get<std::string>();
    h.shard.k = j.at("shard").at(0).get<int>();
    h.shard.n = j.at("shard").at(1).get<int>();
    // merge indexes its shards by k: a header must not make it index or
    // allocate beyond what --shard accepts.
    if (h.shard.n < 1 || h.shard.n > kMaxShards || h.shard.k < 1 || h.shard.k > h.shard.n)
      throw std::runtime_error("shard " + h.shard.text() + " is not K/N with 1 <= K <= N <= " +
                               std::to_string(kMaxShards));
    // linearize's records name their command and count tasks; run's name neither.
    h.command = j.value("command", std::string("run"));
    h.cells = j.at(h.command == "run" ? "cells" : "tasks").get<std::size_t>();
    h.source.path = j.at("source").at("path").get<std::string>();
    h.source.sets = j.at("source").at("sets").get<std::vector<std::string>>();
    h.source.text = j.at("source").at("text").get<std::string>();
    h.study = j.at("identity").at("study");
  } catch (const std::exception& e) {
    throw std::runtime_error(file.string() + ":1: not an imrobust records header (" + e.what() + ")");
  }
  return h;
}

}  // namespace

RecordHeader read_header(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line)) throw std::runtime_error(file.string() + ": cannot read the records header");
  return parse_header(file, line);
}

RecordHeader scan_record_lines(const fs::path& file, const RecordKey& key, const RecordUse& use,
                               const std::function<void(long, const std::string&)>& damaged, std::uint64_t* good_size,
                               std::vector<std::string>* good_lines) {
  std::ifstream in(file, std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line) || in.eof())
    throw std::runtime_error(file.string() + ": cannot read the records header");
  const RecordHeader h = parse_header(file, line);
  if (h.version != kRecordsVersion)
    throw std::runtime_error(file.string() + ": records of an earlier imrobust (format " + std::to_string(h.version) +
                             ", without checksums): compute them again with --force");
  if (h.command != key.command)
    throw std::runtime_error(file.string() + ": records of imrobust " + h.command + ", not of " + key.command);
  if (h.id != key.study_id)
    throw std::runtime_error(file.string() + ": records of study '" + h.study_name + "' (id " + h.id +
                             "), not this study's (id " + key.study_id + ")");
  if (h.cells != key.items)
    throw std::runtime_error(file.string() + ": records of " + std::to_string(h.cells) + " " + key.unit +
                             ", the study has " + std::to_string(key.items));
  if (good_lines) good_lines->push_back(line + "\n");
  std::uint64_t offset = std::uint64_t(in.tellg()), good = offset;
  for (long number = 2;; ++number) {
    if (!std::getline(in, line)) break;
    const bool whole = !in.eof();  // ends with its newline
    try {
      if (!whole) throw std::runtime_error("no newline");
      if (use(line, offset, h.shard) && good_lines) good_lines->push_back(line + "\n");
    } catch (const std::exception& e) {
      // A crash can tear the last line only; anything else is damage.
      if (!whole || in.peek() == std::ifstream::traits_type::eof()) break;
      damaged(number, std::string(e.what()));
    }
    offset = std::uint64_t(in.tellg());
    good = offset;
  }
  if (good_size) *good_size = good;
  return h;
}

namespace {

// Reads the records of `file` line by line (scan_record_lines with run's
// check_record). A line that fails its checks is either the last one (torn
// by a crash: left out) or damage, passed to `damaged` with its line number
// and reason.
RecordHeader scan_records(RecordSet& set, const fs::path& file, const RecordShape& shape, std::uint64_t* good_size,
                          std::vector<std::string>* good_lines,
                          const std::function<void(long, const std::string&)>& damaged) {
  const RecordKey key{"run", shape.study_id, shape.cells, "cells"};
  if (set.where.empty()) {
    set.where.resize(shape.cells);
    set.map_rows.resize(shape.cells);
    set.unstable.resize(shape.cells);
  }
  const int index = int(set.files.size());
  const RecordHeader h = scan_record_lines(
      file, key,
      [&](const std::string& line, std::uint64_t offset, const Shard& shard) {
        CheckedRecord r = check_record(line, shape);
        if (!shard.owns(r.cell))
          throw std::runtime_error("cell " + std::to_string(r.cell) + " is not in shard " + shard.text());
        if (set.has(r.cell)) return false;
        set.where[r.cell] = {index, offset};
        set.map_rows[r.cell] = std::move(r.map_rows);
        set.unstable[r.cell] = std::move(r.unstable);
        ++set.count;
        return true;
      },
      damaged, good_size, good_lines);
  set.files.push_back(file);
  return h;
}

}  // namespace

RecordHeader add_records(RecordSet& set, const fs::path& file, const RecordShape& shape, std::uint64_t* good_size) {
  return scan_records(set, file, shape, good_size, nullptr, [&](long number, const std::string& why) {
    throw DamagedRecords(file.string() + ":" + std::to_string(number) + ": damaged record (" + why + ")");
  });
}

std::size_t drop_damaged_records(const fs::path& file, const RecordShape& shape) {
  RecordSet set;
  std::vector<std::string> lines;
  std::size_t dropped = 0;
  scan_records(set, file, shape, nullptr, &lines, [&](long, const std::string&) { ++dropped; });
  if (dropped == 0) return 0;
  write_atomically(file, [&](std::ostream& out) {
    for (const std::string& l : lines) out << l;
  });
  return dropped;
}

std::size_t drop_damaged_lines(const fs::path& file, const RecordKey& key, const RecordUse& use) {
  std::vector<std::string> lines;
  std::size_t dropped = 0;
  scan_record_lines(file, key, use, [&](long, const std::string&) { ++dropped; }, nullptr, &lines);
  if (dropped == 0) return 0;
  write_atomically(file, [&](std::ostream& out) {
    for (const std::string& l : lines) out << l;
  });
  return dropped;
}

RecordWriter::RecordWriter(const fs::path& file, const std::string& header, std::uint64_t keep_size) : file_(file) {
  fd_ = ::open(file.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | (keep_size > 0 ? 0 : O_TRUNC), 0644);
  if (fd_ < 0) throw std::runtime_error("cannot write " + file.string() + ": " + std::strerror(errno));
  if (keep_size > 0) {
    if (::ftruncate(fd_, off_t(keep_size)) != 0 || ::lseek(fd_, 0, SEEK_END) < 0)
      throw std::runtime_error("cannot write " + file.string() + ": " + std::strerror(errno));
  } else {
    append(header);
    // The file's name too, once: a synced record is of no use in a file
    // that a power loss takes out of its directory.
    sync();
    sync_parent(file);
  }
}

RecordWriter::~RecordWriter() {
  if (fd_ < 0) return;
  if (unsynced_) ::fdatasync(fd_);  // best effort: sync() reports errors
  ::close(fd_);
}

void RecordWriter::append(const std::string& line) {
  std::lock_guard lock(mutex_);
  // One write per record: once it returns, the record outlives a crash or
  // kill -9 of this process (a torn line at most, which the next reader
  // drops). To the disk, against a power loss, at most a second later and
  // before anything says the cell is kept (sync()): an fdatasync per cell
  // would cost more than a short cell.
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw std::runtime_error("cannot write " + file_.string() + ": " + std::strerror(errno));
    done += std::size_t(n);
  }
  unsynced_ = true;
  if (std::chrono::steady_clock::now() - last_sync_ >= std::chrono::seconds(1)) sync_locked();
}

void RecordWriter::sync() {
  std::lock_guard lock(mutex_);
  sync_locked();
}

void RecordWriter::sync_locked() {
  if (!unsynced_) return;
  int rc;
  do rc = ::fdatasync(fd_);
  while (rc != 0 && errno == EINTR);
  if (rc != 0) throw std::runtime_error("cannot sync " + file_.string() + " to disk: " + std::strerror(errno));
  unsynced_ = false;
  last_sync_ = std::chrono::steady_clock::now();
}

InstanceCounts study_instances(const Study& st, const RecordSet& set, std::size_t n_cells) {
  if (!st.adaptive.sequential && st.adaptive.coarse == 0) return dense_instances(st, n_cells);
  static const std::size_t c_samples = map_column("samples");
  InstanceCounts used;
  for (std::size_t c = 0; c < n_cells && c < set.map_rows.size(); ++c)
    if (set.has(c)) {
      ++used.sensored;
      for (const std::string& row : set.map_rows[c])
        used.sensorless += std::stoll(map_row_fields(row).at(c_samples));
    }
  // Refined: the cells computed are all there is (the filled ones run nothing).
  if (st.adaptive.coarse > 0) return used;
  const InstanceCounts rest = dense_instances(st, n_cells - std::min(n_cells, set.count));
  return {used.sensorless + rest.sensorless, used.sensored + rest.sensored};
}

std::vector<std::size_t> map_sources(const Study& st, const RecordSet& set, std::size_t* missing) {
  const std::size_t n = st.grid_speed.size() * st.grid_torque.size();
  if (st.adaptive.coarse == 0) {
    std::vector<std::size_t> src(n, Refinement::kNone);
    for (std::size_t c = 0; c < n; ++c)
      if (set.has(c)) src[c] = c;
    if (missing) *missing = n - set.count;
    return src;
  }
  std::vector<std::size_t> lacking;
  const std::vector<std::size_t> src = replay_refinement(
      st.grid_speed.size(), st.grid_torque.size(), st.adaptive.coarse, [&](std::size_t c) { return set.has(c); },
      [&](std::size_t c) { return cell_verdict(set.map_rows[c], st.adaptive.levels); }, &lacking);
  if (missing) *missing = lacking.size();
  return src;
}

nlohmann::json write_results(const fs::path& dir, const Study& st, const RecordSet& set, const nlohmann::json& run,
                             const std::atomic<bool>* stop) {
  const std::vector<Cell> cells = make_cells(st);
  const std::size_t n_cells = cells.size(), n_obs = st.observers.size(), n_samples = std::size_t(st.samples);
  std::vector<std::string> files = {"map.csv", "samples.csv"};
  const auto check_stop = [&] {
    if (!stop || !stop->load()) return;
    // Without a manifest the files written so far are orphans (a later
    // command would take them for a user's); beside one they are the bytes
    // it lists already (the same records give the same files).
    std::error_code ec;
    if (!fs::exists(dir / "manifest.json", ec))
      for (const char* f : {"map.csv", "observers.csv", "samples.csv", "instances.csv"}) fs::remove(dir / f, ec);
    throw Interrupted("interrupted before " + (dir / "manifest.json").string() + " was written");
  };
  // Every cell reached: computed (its record's rows) or, with
  // adaptive.coarse, filled from the computed cell `src` names.
  std::size_t missing = 0;
  const std::vector<std::size_t> src = map_sources(st, set, &missing);
  write_atomically(dir / "map.csv", [&](std::ostream& out) {
    out << map_header();
    for (std::size_t o = 0; o < n_obs; ++o)
      for (std::size_t c = 0; c < n_cells; ++c) {
        if (src[c] == Refinement::kNone) continue;
        const std::string& row = set.map_rows[src[c]].at(o);
        out << (src[c] == c ? row : filled_map_row(row, cells[c]));
      }
  });
  // Each observer's pairs per machine, over the computed feasible cells.
  MachineOutcomes machines;
  machines.unstable.assign(n_obs, std::vector<double>(n_samples, 0));
  machines.pairs = machines.unstable;
  static const std::size_t c_feasible = map_column("feasible");
  for (std::size_t c = 0; c < n_cells; ++c) {
    if (!set.has(c)) continue;
    for (std::size_t o = 0; o < n_obs; ++o) {
      if (map_row_fields(set.map_rows[c][o]).at(c_feasible) != "1") continue;
      const std::string& flags = set.unstable[c][o];
      for (std::size_t s = 0; s < flags.size() && s < n_samples; ++s)
        machines.pairs[o][s] += 1, machines.unstable[o][s] += flags[s] == '1';
    }
  }
  write_atomically(dir / "observers.csv", observer_table_csv(st, read_csv_table(dir / "map.csv"), machines));
  files.insert(files.begin() + 1, "observers.csv");
  write_atomically(dir / "samples.csv", samples_csv(st, draw_samples(st)));
  if (st.write_instances) {
    // Observer-major like map.csv, but each record is parsed once: a pass in
    // cell order appends each observer's rows (and the sensored rows) to a
    // scratch file of its own, and instances.csv is their concatenation. The
    // rows never sit in memory all at once.
    struct Parts {  // removed however this ends (a full disk, a damaged record)
      std::vector<fs::path> files;
      ~Parts() {
        std::error_code ec;
        for (const fs::path& f : files) fs::remove(f, ec);
      }
    } scratch;
    std::vector<fs::path>& parts = scratch.files;
    for (std::size_t o = 0; o <= n_obs; ++o)
      parts.push_back(dir / (".instances." + std::to_string(o) + ".tmp" + std::to_string(::getpid())));
    {
      std::vector<std::unique_ptr<std::ifstream>> in;
      for (const fs::path& f : set.files) in.push_back(std::make_unique<std::ifstream>(f, std::ios::binary));
      std::vector<std::unique_ptr<std::ofstream>> out;
      for (const fs::path& f : parts) out.push_back(std::make_unique<std::ofstream>(f, std::ios::binary | std::ios::trunc));
      std::string line;
      for (std::size_t c = 0; c < n_cells; ++c) {
        if (!set.has(c)) continue;
        if (c % 64 == 0) check_stop();
        std::ifstream& f = *in[std::size_t(set.where[c].file)];
        f.clear();
        f.seekg(std::streamoff(set.where[c].offset));
        if (!std::getline(f, line))
          throw std::runtime_error("cannot read " + set.files[std::size_t(set.where[c].file)].string());
        const json j = json::parse(line);
        const json& rows = j.at("instances");
        for (std::size_t o = 0; o < n_obs; ++o)
          for (std::size_t s = 0; s < n_samples; ++s) *out[o] << rows.at(o * n_samples + s).get_ref<const std::string&>();
        *out[n_obs] << j.at("sensored").get_ref<const std::string&>();
        for (std::size_t k = 0; k < out.size(); ++k)
          if (!*out[k])
            throw std::runtime_error("cannot write " + parts[k].string() + ": " +
                                     (errno ? std::strerror(errno) : "write error"));
      }
      errno = 0;
      for (std::size_t k = 0; k < out.size(); ++k)
        if (!out[k]->flush())
          throw std::runtime_error("cannot write " + parts[k].string() + ": " +
                                   (errno ? std::strerror(errno) : "write error"));
    }
    write_atomically(dir / "instances.csv", [&](std::ostream& out) {
      out << instances_header();
      for (const fs::path& f : parts) {
        std::ifstream part(f, std::ios::binary);
        if (part.peek() != std::ifstream::traits_type::eof()) out << part.rdbuf();
      }
    });
    files.push_back("instances.csv");
  }
  check_stop();
  // The manifest last: its presence says the files beside it are complete.
  files.push_back("manifest.json");
  json manifest = run_manifest(st, study_instances(st, set, n_cells), n_cells, "run", files, missing == 0, run);
  if (st.adaptive.coarse > 0) {
    std::size_t filled = 0;
    for (std::size_t c = 0; c < n_cells; ++c) filled += src[c] != Refinement::kNone && src[c] != c;
    manifest["counts"]["cells_computed"] = set.count;
    manifest["counts"]["cells_filled"] = filled;
  }
  write_atomically(dir / "manifest.json", manifest.dump(2) + "\n");
  return manifest;
}

}  // namespace imr::engine
