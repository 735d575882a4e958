// `imrobust run` in its three steps, shared by the plain command and the
// MPI one (engine/cmd/mpi_run.cpp): plan (study, output directory, what is
// recorded), compute (cells -> records), finish (files, messages, status).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/cmd/commands.h"
#include "engine/records.h"

namespace imr::engine {

struct RunPlan {
  Study st;
  StudySource src;
  Shard shard;
  std::filesystem::path dir;
  RecordShape shape;  // what its records must look like
  std::vector<Cell> cells;
  std::vector<SampleDraw> samples;
  std::vector<char> recorded;  // per cell: already in DIR/cells.jsonl
  std::uint64_t keep = 0;      // > 0: continue the records file, cut at this size
  std::vector<std::filesystem::path> peers;  // the other shards' directories (a refined shard)
};

// Loads the study and checks the output directory (before any work); an
// exit status when the run must not start.
std::optional<int> plan_run(const RunArgs& a, RunPlan& p);

// The cells of `share` (within the plan's shard) not yet recorded.
std::vector<std::size_t> cells_to_compute(const RunPlan& p, const Shard& share);

// Every recorded cell's map rows (empty: not recorded), from DIR/cells.jsonl
// and the peers' (a peer that has no records yet adds none).
std::vector<std::vector<std::string>> recorded_rows(const RunPlan& p);

// adaptive.coarse: the plan's refinement (engine/refine.h) level by level,
// each level's cells not yet recorded handed to `compute` (with a label for
// the progress line), which records them and says whether to go on; the
// next level is decided from the records.
void refine_levels(const RunPlan& p,
                   const std::function<bool(const std::string& label, const std::vector<std::size_t>& cells)>& compute);

// After the cells ran: the final files (or the shard's message), the resume
// hint if interrupted, and the exit status. `run_extra` joins the
// manifest's "run" section; `resume_prefix` goes before the resume command.
int finish_run(const RunArgs& a, const RunPlan& p, const RunStats& stats, const nlohmann::json& run_extra,
               const std::string& resume_prefix);

}  // namespace imr::engine
