// One cell's time series: every observer's runs on the scalar reference lane
// with trace.csv's rows, for `simulate` and for the one-cell studies of
// `run` (whose map would be a single colour), and their outcome table.
#pragma once

#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include "engine/run.h"
#include "engine/samples.h"

namespace imr::engine {

struct CellTraces {
  std::string trace;  // trace.csv, header included
  std::vector<InstanceResult> sensorless;  // observer-major, samples of the study (those not run: not done)
  InstanceResult sensored;
  long long steps_executed = 0;
  bool stopped = false;
};

// The first `max_samples` samples (or only `only_sample`) of every observer
// at the cell (its noise stream as cell 0's), then the sensored run. A stop
// request (`stop` set) is seen within 4096 samples: the result then has
// `stopped` set and is not to be written.
CellTraces trace_cell(const Study& st, const Cell& cell, const std::vector<SampleDraw>& samples,
                      std::optional<int> only_sample, int max_samples, const std::atomic<bool>* stop = nullptr);

// table.md: one row per observer and sample run, its outcome and metrics.
std::string outcome_table_md(const Study& st, const Cell& cell, const CellTraces& t);

}  // namespace imr::engine
