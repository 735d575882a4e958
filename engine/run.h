// Samples -> blocks of W lanes -> kernel -> one result slot per instance.
// The only place that knows about threads.
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/samples.h"

namespace imr::engine {

// One instance's outcome, plus window means the kernel's metrics do not keep
// (true speed, |psi|^2 and torque of the plant, from the trace sink).
struct InstanceResult {
  LaneMetrics m;
  double speed_true = 0, psi_sq = 0, te = 0;
  bool done = false;
};

// What the blocks' lanes did: lane-steps run (every lane of every block to
// the block's last sample, the lanes that pad a group's last block
// included) and of those the live ones (an instance before it diverged).
// A frozen or padding lane costs a full lane: live / run is the useful
// fraction of the kernel's rate.
struct LaneUse {
  std::atomic<long long> run{0}, live{0};
};

// Blocks are uniform in their DriveConfig, so instances are grouped by
// observer (and the sensored runs form a group of their own).
struct WorkGroup {
  DriveConfig config;
  int observer = 0;  // its index in kernels/observers.h's list
  std::vector<std::size_t> slots;  // result slots, in order
};

// The most blocks a job steps together (engine/run_blocks.h): the more, the
// fewer lanes compaction leaves partly empty, but a job is also the unit the
// threads share.
inline constexpr std::size_t kGangBlocks = 8;

struct WorkPlan {
  std::vector<WorkGroup> groups;
  std::function<InstanceSpec(std::size_t slot)> spec_of;
  std::function<void(std::size_t slot)> on_done;  // after a slot's result is stored (any thread)
  long steps = 0;
  OutcomeThresholds thresholds;
  std::vector<InstanceResult>* results = nullptr;
  const std::atomic<bool>* stop = nullptr;       // checked before each block
  std::atomic<long long>* steps_executed = nullptr;
  LaneUse* lane_use = nullptr;
};

// Runs every block of the plan on lane type L (one instantiation per
// supported width, in its own translation unit).
template <class L>
void execute_plan(const WorkPlan& plan);

// Dispatch on the study's precision and lane width.
void execute_plan(const WorkPlan& plan, Precision precision, int lanes);
std::string lane_type_name(Precision precision, int lanes);


// A finished cell: its sensored run and every sensorless instance.
struct CellResults {
  std::size_t cell = 0;  // index into make_cells(st)
  InstanceResult sensored;
  std::vector<InstanceResult> sensorless;  // observer * samples + sample
  // Samples each observer used (adaptive.sequential: the first used[o];
  // the others did not run). Empty: every sample.
  std::vector<int> used;
  int samples_used(std::size_t observer, int samples) const { return used.empty() ? samples : used[observer]; }
};

struct RunOptions {
  int threads = 0;        // 0: all cores
  bool quiet = false;
  std::string progress_label;  // before the progress line (a refined run's level)
  const std::atomic<bool>* stop = nullptr;
};

struct RunStats {
  double wall_seconds = 0;
  long long steps_executed = 0;
  long long lane_steps_run = 0, lane_steps_live = 0;  // LaneUse's
  long long instances_computed = 0;  // instances of the cells handed to on_cell (sensored runs included)
  int threads = 0;
  std::size_t cells_done = 0;  // handed to on_cell
  bool interrupted = false;    // stopped before every listed cell was done
};

// The drives spec_of(0..count-1) of one observer at one cell, simulated as
// run's blocks simulate them, after the cell's sensored reference when
// asked; nullopt when `stop` came first. The tolerance's deviations and the
// sensitivity's design points.
struct CellDrives {
  InstanceResult sensored;
  std::vector<InstanceResult> drives;
};
std::optional<CellDrives> simulate_drives(const Study& st, const Cell& cell, std::size_t cell_index,
                                          const ObserverChoice& obs, std::size_t count,
                                          const std::function<InstanceSpec(std::size_t)>& spec_of,
                                          bool with_sensored, const std::atomic<bool>* stop);

// Sums a part's stats into a total (wall times add: the parts ran one after the other).
void add_run_stats(RunStats& total, const RunStats& part);

// Computes the listed cells (indices into `cells`) in batches of a bounded
// number of instances (with adaptive.sequential, round by round: a cell's
// observers stop as soon as their intervals are decided, engine/sequential.h)
// and hands each cell to `on_cell` as soon as its last
// instance finishes (from a worker thread, possibly several at once); a
// batch's per-instance results are dropped before the next batch starts, so
// memory does not grow with the number of cells.
RunStats run_cells(const Study& st, const std::vector<Cell>& cells, const std::vector<SampleDraw>& samples,
                   const std::vector<std::size_t>& todo, const RunOptions& opt,
                   const std::function<void(const CellResults&)>& on_cell);

}  // namespace imr::engine
