#include "engine/cmd/commands.h"
#include "engine/cmd/images.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "engine/csv_table.h"
#include "engine/durable.h"
#include "engine/cmd/linearize.h"
#include "engine/map.h"
#include "engine/out_dir.h"
#include "engine/output.h"
#include "engine/pipeline.h"
#include "engine/cmd/record_dir.h"
#include "engine/records.h"
#include "engine/figures/render.h"
#include "engine/cmd/run_plan.h"
#include "engine/study.h"
#include "engine/study_schema.h"
#include "engine/traces.h"

namespace imr::engine {

namespace fs = std::filesystem;

namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream buf;
  buf << in.rdbuf();
  return buf.str();
}

}  // namespace

std::string shell_quote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-./=:,+@%") ==
                        std::string::npos)
    return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string resume_command(const std::vector<std::string>& argv, const std::string& prefix) {
  std::string line = prefix;
  for (const std::string& w : argv) {
    if (w == "--force" || w == "--resume") continue;
    if (!line.empty()) line += ' ';
    line += shell_quote(w);
  }
  return line + (line.empty() ? "" : " ") + "--resume";
}

std::size_t DirState::recorded() const { return std::size_t(std::count(has.begin(), has.end(), char(1))); }

DirState prepare_out_dir(const fs::path& dir, const RecordedCommand& cmd, const nlohmann::json& study,
                         const Shard& shard, bool resume, bool force, bool drop_damaged, bool quiet) {
  DirState state;
  const std::string& id = cmd.key.study_id;
  const std::size_t n_cells = cmd.key.items;
  const std::string& unit = cmd.key.unit;
  std::error_code ec;
  const bool existed = fs::exists(dir, ec);
  const fs::path records = dir / cmd.records_file;
  // Without records the contract of every command applies (a file in the
  // way, another command's results, a user's own map.csv); records claim
  // the run's files even before its manifest is written.
  if (!(existed && fs::exists(records, ec))) try {
      check_output_dir(dir, cmd.command, cmd.files, force);
    } catch (const OutDirRefusal& e) {
      throw Refusal(e.what());
    }
  std::string other;  // why the directory holds someone else's results
  bool same = false, complete = false;
  bool earlier_build = false;  // this study, computed by another build of imrobust
  std::vector<std::string> old_files = {cmd.records_file};
  old_files.insert(old_files.end(), cmd.files.begin(), cmd.files.end());
  old_files.push_back("manifest.json");
  if (existed && fs::exists(dir / "manifest.json")) {
    try {
      const nlohmann::json m = nlohmann::json::parse(read_text(dir / "manifest.json"));
      if (m.value("command", "") != cmd.command) {
        const DirResults theirs = read_dir_results(dir);
        other = results_text(theirs);
        old_files.insert(old_files.end(), theirs.files.begin(), theirs.files.end());  // what --force replaces
      } else {
        for (const auto& f : m.value("files", nlohmann::json::array()))
          if (f.is_string() && f.get<std::string>().find('/') == std::string::npos) old_files.push_back(f);
        const std::string mid = identity_id({{"study", m.at("study")}, {"build", m.at("build")}});
        if (mid != id && m.at("study") == study)
          earlier_build = true;
        else if (mid != id)
          other = "results of study '" + m.value("study_name", std::string("?")) + "' (id " + mid + ")";
        else
          same = true, complete = m.value("complete", false);
      }
    } catch (const std::exception& e) {
      other = "a manifest.json that is not imrobust's (" + std::string(e.what()) + ")";
    }
  }
  // Another command's records (a shard has no manifest): theirs, not ours.
  for (const auto& [file, command] : {std::pair<std::string, std::string>{kRecordsFile, "run"},
                                      {kLinearRecordsFile, "linearize"},
                                      {kToleranceRecordsFile, "tolerance"}})
    if (file != cmd.records_file && existed && fs::exists(dir / file, ec)) {
      if (other.empty()) other = "records of imrobust " + command + " (" + file + ")";
      old_files.push_back(file);
    }
  if (existed && fs::exists(records)) {
    std::optional<RecordHeader> h;
    try {
      h = read_header(records);
    } catch (const std::exception& e) {
      other = e.what();
    }
    if (h && h->id != id && h->study == study && h->shard.k == shard.k && h->shard.n == shard.n)
      earlier_build = true;
    else if (h && h->id != id)
      other = "records of study '" + h->study_name + "' (id " + h->id + ")";
    else if (h && (h->shard.k != shard.k || h->shard.n != shard.n))
      other = "records of shard " + h->shard.text() + " of this study";
    else if (h && !force) {
      try {
        if (drop_damaged && resume)
          if (const std::size_t dropped = cmd.drop_damaged(records); dropped > 0 && !quiet)
            std::cerr << "imrobust: dropped " << dropped << " damaged record" << (dropped == 1 ? "" : "s") << " from "
                      << records.string() << "; their " << unit << " are computed again\n";
        state.has = cmd.read(records, &state.keep);
      } catch (const DamagedRecords& e) {
        throw Refusal(std::string(e.what()) + "; --resume --drop-damaged computes the damaged " + unit +
                      " again, --force discards every record");
      } catch (const std::exception& e) {
        throw Refusal(std::string(e.what()) + "; --force discards these records");
      }
      state.records = true;
      same = true;
      complete = cmd.complete ? cmd.complete(records) : state.recorded() == shard.owned(n_cells);
    }
  }
  const std::string here = dir.string() + " holds ";
  if (!other.empty() && !force)
    throw Refusal(here + other + ", not this study's (id " + id + ")" + (resume ? ": cannot resume" : "") +
                  "; choose another --out, or --force to replace them");
  // Records never mix builds; but the same study from an earlier build (the
  // README's command after a rebuild) is simply computed again, and a complete
  // result rewritten from its records, so that a repeated command just works.
  if (earlier_build && other.empty() && !force) {
    if (resume)
      throw Refusal(here + "this study's results from another build of imrobust: cannot resume them (records "
                           "never mix builds); run without --resume, or with --force, to compute them again");
    if (!quiet) std::cerr << "imrobust: " << here << "this study's results from another build; computing them again\n";
    force = true;
  }
  if (same && complete && !resume && !force) {
    if (!quiet)
      std::cerr << "imrobust: " << here << "the complete results of this study: rewriting the files from "
                << cmd.records_file << " (--force computes them again)\n";
    resume = true;
  }
  if (same && !resume && !force) {
    throw Refusal(here + "unfinished results of this study (" + std::to_string(state.recorded()) + " of " +
                  std::to_string(shard.owned(n_cells)) + " " + unit + "); --resume finishes them, --force starts over");
  }
  try {
    create_writable_dir(dir);
  } catch (const OutDirRefusal& e) {
    throw Refusal(e.what());
  }
  remove_stale_scratch(dir);
  if (force && existed) {
    for (const std::string& f : old_files) fs::remove(dir / f, ec);
    state = DirState{};
  }
  if (!resume) state = DirState{};
  return state;
}

fs::path default_dir(const std::string& out, const fs::path& fallback) { return out.empty() ? fallback : fs::path(out); }

fs::path claim_merge_dir(const MergeArgs& a, const fs::path& fallback, const RecordedCommand& cmd,
                         const nlohmann::json& study) {
  const fs::path dir = default_dir(a.out, fallback);
  for (const std::string& d : a.dirs)
    if (fs::exists(dir) && fs::equivalent(dir, d)) throw Refusal("--out " + dir.string() + " is one of the shards");
  try {
    lock_output_dir(dir);
  } catch (const std::runtime_error& e) {
    throw Refusal(e.what());
  }
  prepare_out_dir(dir, cmd, study, Shard{}, false, a.force, false, a.quiet);
  return dir;
}

std::optional<Shard> parse_shard(const std::string& text) {
  Shard s;
  char slash = 0;
  std::istringstream in(text);
  if (!(in >> s.k >> slash >> s.n) || slash != '/' || !in.eof() || s.n < 1 || s.n > kMaxShards || s.k < 1 || s.k > s.n)
    return std::nullopt;
  return s;
}

namespace {

// DIR/cells.jsonl and the peers' records in one set (a peer without
// records yet adds none); a peer of another study or split is refused.
RecordSet records_with_peers(const fs::path& dir, const std::vector<fs::path>& peers, const RecordShape& shape,
                             int shards) {
  RecordSet set;
  if (fs::exists(dir / kRecordsFile)) add_records(set, dir / kRecordsFile, shape);
  for (const fs::path& peer : peers) {
    const fs::path file = peer / kRecordsFile;
    if (!fs::exists(file)) continue;
    const RecordHeader h = read_header(file);
    if (h.id != shape.study_id || h.shard.n != shards)
      throw Refusal(file.string() + ": not a shard of this study's " + std::to_string(shards) + " (study id " + h.id +
                    ", shard " + h.shard.text() + ")");
    add_records(set, file, shape);
  }
  return set;
}

// run's records: DIR/cells.jsonl, checked by check_record; `st` (refined
// studies) says when they are complete.
RecordedCommand run_records(const RecordShape& shape, const Study* st = nullptr,
                            const std::vector<fs::path>& peers = {}, int shards = 1) {
  RecordedCommand c;
  c.command = "run";
  c.records_file = kRecordsFile;
  c.files = {"map.csv", "observers.csv", "samples.csv", "instances.csv"};
  c.key = {"run", shape.study_id, shape.cells, "cells"};
  c.read = [shape](const fs::path& file, std::uint64_t* keep) {
    RecordSet set;
    add_records(set, file, shape, keep);
    std::vector<char> has;
    for (std::size_t k = 0; k < shape.cells; ++k) has.push_back(set.has(k));
    return has;
  };
  c.drop_damaged = [shape](const fs::path& file) { return drop_damaged_records(file, shape); };
  if (st && st->adaptive.coarse > 0)
    c.complete = [shape, st, peers, shards](const fs::path& file) {
      const RecordSet set = records_with_peers(file.parent_path(), peers, shape, shards);
      std::size_t missing = 0;
      map_sources(*st, set, &missing);
      return missing == 0;
    };
  return c;
}

// Draws the images of a finished result directory (draw_into_manifest).
bool render_results(const fs::path& dir, nlohmann::json& manifest, bool quiet) {
  return draw_into_manifest(dir, manifest, [&] { return render_directory(dir, quiet); });
}

// The CSVs of a drive that worked nowhere are written (they are what was
// computed), but its maps would be NaN: a failure, said so.
bool fails_everywhere(const fs::path& dir) {
  if (!drive_fails_everywhere(read_csv_table(dir / "map.csv"))) return false;
  std::cerr << "imrobust: error: the drive worked nowhere: every sample of every observer was lost (diverged or "
               "at a limit) and no cell's sensored drive reached its point, so every map would be NaN (none drawn; "
            << (dir / "map.csv").string()
            << " has the rows). Check the machine's parameters, the control's gains and run.Ts against the "
               "ranges in studies/README.md\n";
  return true;
}

// A one-cell study's map is a single colour: its time series (the first
// kMaxTracedSamples samples of every observer) and a table say more.
constexpr int kMaxTracedSamples = 4;
void add_cell_traces(const RunPlan& p, nlohmann::json& manifest) {
  const CellTraces t = trace_cell(p.st, p.cells.front(), p.samples, std::nullopt, kMaxTracedSamples);
  write_atomically(p.dir / "trace.csv", t.trace);
  write_atomically(p.dir / "table.md", outcome_table_md(p.st, p.cells.front(), t));
  manifest["files"].push_back("trace.csv");
  manifest["files"].push_back("table.md");
  manifest["traces"] = {{"samples", std::min(p.st.samples, kMaxTracedSamples)}, {"trace_every", p.st.trace_every}};
  write_atomically(p.dir / "manifest.json", manifest.dump(2) + "\n");
}

}  // namespace

int validate_command(const std::string& study, const std::vector<std::string>& sets) {
  const std::optional<Study> st = load_or_report(study, sets);
  if (!st) return kExitBadInput;
  const std::size_t cells = st->grid_speed.size() * st->grid_torque.size();
  std::cout << st->source << ": ok: study '" << st->name << "', " << st->observers.size() << " observer(s), " << cells
            << " cells x " << st->samples << " samples, " << st->steps << " steps of " << st->Ts_s * 1e6 << " us\n";
  return kExitOk;
}

std::optional<int> plan_run(const RunArgs& a, RunPlan& p) {
  std::optional<Study> loaded = load_or_report(a.study, a.sets, &p.src);
  if (!loaded) return kExitBadInput;
  p.st = std::move(*loaded);
  const std::optional<Shard> shard = a.shard.empty() ? Shard{} : parse_shard(a.shard);
  if (!shard) {
    std::cerr << "imrobust: --shard " << a.shard << ": expected K/N with 1 <= K <= N <= " << kMaxShards << "\n";
    return kExitBadInput;
  }
  p.shard = *shard;
  if (p.st.adaptive.coarse > 0 && p.shard.n > 1 && int(a.peers.size()) != p.shard.n - 1) {
    std::cerr << "imrobust: --shard " << a.shard << ": adaptive.coarse refines level by level from every cell's "
              << "verdict: give the other " << p.shard.n - 1 << " shards' output directories as --peers DIR... "
              << "(read between levels; a shared filesystem), or run the study in one process\n";
    return kExitBadInput;
  }
  if (!a.peers.empty() && p.st.adaptive.coarse == 0) {
    std::cerr << "imrobust: --peers is for the shards of a refined study (adaptive.coarse > 0): each shard of "
                 "this one needs only its own cells\n";
    return kExitBadInput;
  }
  for (const std::string& d : a.peers) p.peers.emplace_back(d);
  p.dir = default_dir(a.out, fs::path("out") / p.st.name);
  p.cells = make_cells(p.st);
  DirState state;
  try {
    lock_output_dir(p.dir);
  } catch (const std::exception& e) {
    std::cerr << "imrobust: " << e.what() << "\n";
    return kExitBadInput;
  }
  try {
    p.shape = record_shape(p.st);
    state = prepare_out_dir(p.dir, run_records(p.shape, &p.st, p.peers, p.shard.n), p.st.resolved, p.shard, a.resume,
                            a.force, a.drop_damaged, a.quiet);
  } catch (const Refusal& e) {
    std::cerr << "imrobust: " << e.what() << "\n";
    return kExitBadInput;
  }
  p.samples = draw_samples(p.st);
  p.recorded.assign(p.cells.size(), 0);
  p.keep = 0;
  if (state.records) {
    p.recorded = state.has;
    p.keep = state.keep;
    if (!a.quiet)
      std::cerr << "imrobust: resuming: " << state.recorded() << " cells are in " << (p.dir / kRecordsFile).string()
                << "\n";
  }
  return std::nullopt;
}

std::vector<std::size_t> cells_to_compute(const RunPlan& p, const Shard& share) {
  std::vector<std::size_t> todo;
  for (std::size_t c = 0; c < p.cells.size(); ++c)
    if (p.shard.owns(c) && share.owns(c) && !p.recorded[c]) todo.push_back(c);
  return todo;
}

int finish_run(const RunArgs& a, const RunPlan& p, const RunStats& stats, const nlohmann::json& run_extra,
               const std::string& resume_prefix) {
  const fs::path records = p.dir / kRecordsFile;
  RecordSet set;
  add_records(set, records, p.shape);
  const std::size_t owned = p.shard.owned(p.cells.size());
  nlohmann::json run = run_section(p.st, study_instances(p.st, set, p.cells.size()), stats);
  run["cells_computed"] = stats.cells_done;
  run.update(run_extra);
  if (stats.interrupted) {
    const std::string line = resume_command(a.argv, resume_prefix);
    // The records are synced: say so before the files for the finished
    // cells, which can take long (under mpirun, SIGKILL follows the SIGTERM
    // that stopped the ranks by one second).
    std::cerr << "imrobust: interrupted: " << set.count << " of " << owned << " cells are kept in "
              << records.string() << "; to finish them run\n  " << line << "\n";
    if (p.shard.n == 1) write_results(p.dir, p.st, set, run);
    return kExitInterrupted;
  }
  if (p.shard.n > 1) {
    if (!a.quiet)
      std::cerr << "imrobust: shard " << p.shard.text() << " complete ("
                << (p.st.adaptive.coarse > 0 ? set.count : owned) << " cells) in " << records.string()
                << "; with every shard done, imrobust merge DIR_1 ... DIR_" << p.shard.n << " --out DIR\n";
    return kExitOk;
  }
  nlohmann::json manifest = write_results(p.dir, p.st, set, run);
  if (p.cells.size() == 1) add_cell_traces(p, manifest);
  if (fails_everywhere(p.dir)) return kExitFailure;
  if (a.render && p.st.render && !render_results(p.dir, manifest, a.quiet)) return kExitFailure;
  if (!a.quiet && stats.cells_done == 0)
    std::cerr << "imrobust: wrote " << p.dir.string() << "/map.csv from " << records.string()
              << " (nothing left to compute)\n";
  else if (!a.quiet)
    std::cerr << "imrobust: wrote " << p.dir.string() << "/map.csv (" << stats.wall_seconds << " s, "
              << manifest["run"]["instance_steps_per_s"].get<double>() << " instance-steps/s)\n";
  return kExitOk;
}

std::vector<std::vector<std::string>> recorded_rows(const RunPlan& p) {
  const RecordSet set = records_with_peers(p.dir, p.peers, p.shape, p.shard.n);
  std::vector<std::vector<std::string>> rows(p.cells.size());
  for (std::size_t c = 0; c < p.cells.size(); ++c)
    if (set.has(c)) rows[c] = set.map_rows[c];
  return rows;
}

void refine_levels(const RunPlan& p,
                   const std::function<bool(const std::string& label, const std::vector<std::size_t>& cells)>& compute) {
  Refinement r(p.st.grid_speed.size(), p.st.grid_torque.size(), p.st.adaptive.coarse);
  std::vector<std::vector<std::string>> rows = recorded_rows(p);
  for (int level = 0; !r.done(); ++level) {
    std::vector<std::size_t> todo;
    for (std::size_t c : r.level_cells())
      if (rows[c].empty()) todo.push_back(c);
    if (!compute("level " + std::to_string(level) + " of " + std::to_string(p.st.adaptive.coarse) + ": ", todo)) return;
    rows = recorded_rows(p);
    r.advance([&](std::size_t c) { return cell_verdict(rows[c], p.st.adaptive.levels); });
  }
}

namespace {

// A refined shard between levels: until every cell of the level is in its
// own or a peer's records; false if a stop request came first.
bool wait_for_peers(const RunPlan& p, const std::vector<std::size_t>& cells, const std::string& label,
                    const std::atomic<bool>* stop, bool quiet) {
  auto last_note = std::chrono::steady_clock::now();
  // The records are read again only when a peer's file has grown.
  const auto sizes = [&] {
    std::vector<std::uintmax_t> v;
    std::error_code ec;
    for (const fs::path& d : p.peers) v.push_back(fs::file_size(d / kRecordsFile, ec));
    return v;
  };
  std::vector<std::uintmax_t> seen;
  std::size_t missing = cells.size();
  for (;;) {
    if (std::vector<std::uintmax_t> now = sizes(); now != seen) {
      seen = std::move(now);
      const std::vector<std::vector<std::string>> rows = recorded_rows(p);
      missing = 0;
      for (std::size_t c : cells) missing += rows[c].empty();
    }
    if (missing == 0) return true;
    if (stop && stop->load()) return false;
    if (!quiet && std::chrono::steady_clock::now() - last_note > std::chrono::seconds(10)) {
      std::cerr << "imrobust: shard " << p.shard.text() << ", " << label << "waiting for " << missing
                << " cells of the other shards (--peers)\n";
      last_note = std::chrono::steady_clock::now();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

}  // namespace

int run_command(const RunArgs& a, const std::atomic<bool>* stop) {
  RunPlan p;
  try {
    if (const std::optional<int> refused = plan_run(a, p)) return *refused;
    RunStats stats;
    {
      RecordWriter writer(p.dir / kRecordsFile, header_line(p.st, p.src, p.shard), p.keep);
      RunOptions opt;
      opt.threads = a.threads;
      opt.quiet = a.quiet;
      opt.stop = stop;
      const auto record = [&](const CellResults& r) {
        writer.append(cell_record(p.st, p.shape.study_id, p.cells[r.cell], p.samples, r));
      };
      if (p.st.adaptive.coarse == 0) {
        stats = run_cells(p.st, p.cells, p.samples, cells_to_compute(p, Shard{}), opt, record);
      } else {
        refine_levels(p, [&](const std::string& label, const std::vector<std::size_t>& todo) {
          std::vector<std::size_t> mine;
          for (std::size_t c : todo)
            if (p.shard.owns(c)) mine.push_back(c);
          opt.progress_label = label;
          add_run_stats(stats, run_cells(p.st, p.cells, p.samples, mine, opt, record));
          if (stats.interrupted) return false;
          if (mine.size() == todo.size()) return true;
          writer.sync();
          stats.interrupted = !wait_for_peers(p, todo, label, stop, a.quiet);
          return !stats.interrupted;
        });
      }
      writer.sync();
    }
    return finish_run(a, p, stats, nlohmann::json::object(), "");
  } catch (const std::exception& e) {
    std::cerr << "imrobust: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

int merge_command(const MergeArgs& a, const std::atomic<bool>* stop) {
  try {
    if (a.dirs.empty()) throw Refusal("merge needs the shard directories");
    std::vector<RecordHeader> headers;
    for (const std::string& d : a.dirs) {
      // run's records, linearize's or tolerance's.
      fs::path f = fs::path(d) / kRecordsFile;
      if (!fs::exists(f)) f = fs::path(d) / kLinearRecordsFile;
      if (!fs::exists(f)) f = fs::path(d) / kToleranceRecordsFile;
      if (!fs::exists(f))
        throw Refusal(d + ": no " + kRecordsFile + ", " + kLinearRecordsFile + " or " + kToleranceRecordsFile +
                      " (not the output of imrobust run, linearize or tolerance --shard)");
      try {
        headers.push_back(read_header(f));
      } catch (const std::exception& e) {
        throw Refusal(e.what());
      }
    }
    const RecordHeader& h0 = headers.front();
    std::vector<int> seen(std::size_t(h0.shard.n) + 1, -1);
    for (std::size_t i = 0; i < headers.size(); ++i) {
      const RecordHeader& h = headers[i];
      if (h.command != h0.command)
        throw Refusal(a.dirs[i] + " holds records of imrobust " + h.command + ", " + a.dirs[0] + " of imrobust " +
                      h0.command);
      if (h.id != h0.id)
        throw Refusal(a.dirs[i] + " holds study '" + h.study_name + "' (id " + h.id + "), " + a.dirs[0] +
                      " holds study '" + h0.study_name + "' (id " + h0.id + "): shards of different studies or builds");
      if (h.shard.n != h0.shard.n)
        throw Refusal(a.dirs[i] + " is shard " + h.shard.text() + ", " + a.dirs[0] + " is shard " + h0.shard.text());
      if (seen[std::size_t(h.shard.k)] >= 0)
        throw Refusal(a.dirs[std::size_t(seen[std::size_t(h.shard.k)])] + " and " + a.dirs[i] + " are both shard " +
                      h.shard.text() + " (overlapping shards)");
      seen[std::size_t(h.shard.k)] = int(i);
    }
    for (int k = 1; k <= h0.shard.n; ++k)
      if (seen[std::size_t(k)] < 0)
        throw Refusal("shard " + std::to_string(k) + "/" + std::to_string(h0.shard.n) + " is missing");
    if (h0.command == "linearize" || h0.command == "tolerance") return merge_linearize(a, headers, stop);
    // The study as the shards recorded it (its file may have changed since).
    std::optional<Study> loaded = load_or_report(h0.source);
    if (!loaded) return kExitBadInput;
    const Study st = std::move(*loaded);
    if (study_id(st) != h0.id)
      throw Refusal("the shards were computed by another build of imrobust (study id " + h0.id + ", this build gives " +
                    study_id(st) + ")");
    const RecordShape shape = record_shape(st);
    const std::size_t n_cells = shape.cells;
    RecordSet set;
    for (std::size_t i = 0; i < headers.size(); ++i) {
      const std::size_t before = set.count;
      try {
        add_records(set, fs::path(a.dirs[i]) / kRecordsFile, shape);
      } catch (const DamagedRecords& e) {
        std::string cmd = "imrobust run " + shell_quote(h0.source.path);
        for (const std::string& kv : h0.source.sets) cmd += " --set " + shell_quote(kv);
        throw Refusal(std::string(e.what()) + "; to compute its damaged cells again run\n  " + cmd + " --shard " +
                      headers[i].shard.text() + " --out " + shell_quote(a.dirs[i]) + " --resume --drop-damaged");
      }
      // A refined study's shards are judged together, below.
      const std::size_t owned = headers[i].shard.owned(n_cells);
      if (st.adaptive.coarse == 0 && set.count - before != owned)
        throw Refusal(a.dirs[i] + ": shard " + headers[i].shard.text() + " is unfinished (" +
                      std::to_string(set.count - before) + " of " + std::to_string(owned) +
                      " cells); finish it with imrobust run ... --shard " + headers[i].shard.text() + " --resume");
    }
    if (st.adaptive.coarse > 0) {
      std::size_t missing = 0;
      map_sources(st, set, &missing);
      if (missing > 0)
        throw Refusal("the shards' records do not finish the refinement (" + std::to_string(missing) +
                      " cells of its next level missing); finish the shards with imrobust run ... --shard K/N "
                      "--peers ... --resume");
    }
    const fs::path dir = claim_merge_dir(a, fs::path("out") / st.name, run_records(shape), st.resolved);
    const auto t0 = std::chrono::steady_clock::now();
    nlohmann::json manifest = write_results(dir, st, set, {}, stop);
    manifest["run"] = {{"merged_shards", h0.shard.n},
                       {"wall_time_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
    write_atomically(dir / "manifest.json", manifest.dump(2) + "\n");
    if (fails_everywhere(dir)) return kExitFailure;
    if (a.render && st.render && !render_results(dir, manifest, a.quiet)) return kExitFailure;
    if (!a.quiet) std::cerr << "imrobust: merged " << a.dirs.size() << " shards into " << dir.string() << "\n";
    return kExitOk;
  } catch (const Interrupted& e) {
    std::cerr << "imrobust: merge: " << e.what() << "; the shards are as they were, the same merge starts again\n";
    return kExitInterrupted;
  } catch (const Refusal& e) {
    std::cerr << "imrobust: merge: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "imrobust: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

int render_command(const std::string& dir) {
  // render rewrites the PNGs: not while another process writes the directory.
  std::error_code ec;
  if (fs::is_directory(dir, ec)) {
    try {
      lock_output_dir(dir);
    } catch (const std::exception& e) {
      std::cerr << "imrobust: " << e.what() << "\n";
      return kExitBadInput;
    }
  }
  const bool linear = fs::exists(fs::path(dir) / "linear_map.csv") || fs::exists(fs::path(dir) / "spectra.csv") ||
                      fs::exists(fs::path(dir) / "tolerance.csv") || fs::exists(fs::path(dir) / "compare.csv") ||
                      fs::exists(fs::path(dir) / "tune.csv");
  if (!fs::exists(fs::path(dir) / "map.csv") && !fs::exists(fs::path(dir) / "trace.csv") && !linear) {
    std::cerr << dir << ": no map.csv, trace.csv, linear_map.csv, tolerance.csv, compare.csv or tune.csv to render\n";
    return kExitBadInput;
  }
  // What render reads must be what the engine wrote: a damaged file is bad
  // input (exit 2, file and line), not a crash or a silent half-picture.
  try {
    const fs::path manifest = fs::path(dir) / "manifest.json";
    if (!fs::exists(manifest)) {
      std::cerr << manifest.string() << ": missing (the study's facts for the titles and lines)\n";
      return kExitBadInput;
    }
    try {
      if (!nlohmann::json::parse(read_text(manifest)).is_object()) {
        std::cerr << manifest.string() << ": not a JSON object\n";
        return kExitBadInput;
      }
    } catch (const nlohmann::json::exception& e) {
      std::cerr << manifest.string() << ": not JSON: " << e.what() << "\n";
      return kExitBadInput;
    }
    for (const RenderedCsv& kind : rendered_csvs()) {
      const fs::path p = fs::path(dir) / kind.file;
      if (fs::exists(p)) check_rendered_csv(read_csv_table(p), kind, p.string());
    }
    render_directory(dir, false);
    if (linear) render_linear_directory(dir, false);
    return kExitOk;
  } catch (const CsvError& e) {
    std::cerr << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "imrobust: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

int keys_command() {
  std::cout << schema::key_reference_markdown();
  std::cout.flush();
  return std::cout ? kExitOk : kExitFailure;
}

}  // namespace imr::engine
