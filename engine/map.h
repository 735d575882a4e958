// Per-instance results -> per-cell statistics, each cell reduced in sample
// order (never in completion order), so the numbers do not depend on threads.
#pragma once

#include <string>
#include <vector>

#include "engine/csv_table.h"
#include "engine/refine.h"
#include "engine/run.h"

namespace imr::engine {

struct CellSummary {
  std::string observer;
  double speed = 0, torque = 0, omega = 0;
  int samples = 0, unstable = 0;
  int outcome_count[kOutcomeCount] = {};
  double p_unstable = 0, p_lo = 0, p_hi = 0;  // p_lo, p_hi: Wilson 95 %
  double p_exact_lo = 0, p_exact_hi = 0;        // Clopper-Pearson 95 % (engine/sequential.h)
  double err_ss_mean = 0, err_ss_p95 = 0, err_ss_max = 0;  // of each sample's max |omega_hat - omega| in the window
  double te_ripple_mean = 0;
  double err_signed_mean = 0, torque_err_mean = 0, flux_angle_err_mean = 0, growth_median = 0;
  double p_lost = 0, p_oscillating = 0;  // p_unstable by kind: lost (diverged or at a limit), oscillating
  double flux_mag_err_mean = 0;          // of |psi_hat|/|psi| - 1, the samples that did not diverge
  double speed_true = 0, omega_s = 0;
  bool feasible = true;
  std::size_t cell = 0;  // its index: filled_from of a computed row
};

// The samples observer o used in a finished cell: what the run recorded
// (CellResults::used), or for results of every sample (a one-cell run's
// traces) what adaptive.sequential would have used of them.
int samples_used(const Study& st, const CellResults& r, std::size_t o);

// The cell's sensored reference run reached it: the plant stayed finite and
// off its limits, and the torque (or speed) reached the reference.
bool feasible(const Study& st, const Cell& cell, const InstanceResult& sensored);

// A finished cell's summaries, one per observer in study order.
std::vector<CellSummary> summarize_cell(const Study& st, const Cell& cell, const std::vector<SampleDraw>& samples,
                                        const CellResults& r);

// An outcome as instances.csv names it is one of the unstable ones.
bool is_unstable_outcome(const std::string& name);

// Wilson score interval for k successes out of n at 95%.
void wilson95(int k, int n, double& lo, double& hi);

// The columns of map.csv: the contract's first, in its order.
const std::vector<std::string>& map_columns();
std::string map_header();
// A column's index in map_columns() (its size for a name not there).
std::size_t map_column(const char* name);
// A map row's fields (its newline, if any, dropped).
std::vector<std::string> map_row_fields(const std::string& row);
std::string map_row(const CellSummary& r);  // with its newline
// A computed cell's rows (one per observer) as adaptive refinement sees
// them: a class of every observer's feasibility and verdict at each level,
// undecided when an exact interval holds a level.
CellVerdict cell_verdict(const std::vector<std::string>& map_rows, const std::vector<double>& levels);
// A filled cell's row: the source row's statistics at `cell`'s point,
// computed = 0 (filled_from stays the source's index).
std::string filled_map_row(const std::string& source_row, const Cell& cell);
// Per observer and machine (sample): its unstable and its counted (cell,
// sample) pairs over the computed feasible cells.
struct MachineOutcomes {
  std::vector<std::vector<double>> unstable, pairs;  // [observer][sample]
};
// observers.csv from map.csv's rows: one row per observer over the feasible
// cells, the expected unstable fraction of the plane (mean p_unstable), the
// cells unstable for most samples, and the worst steady-state speed error of
// the cells where no sample was unstable; then from `machines` the pooled
// unstable fraction of the pairs with two 95 % intervals: Wilson's, as if
// the pairs were independent, and a bootstrap resampling machines (a
// machine's pairs at every cell together), which they are not.
const std::vector<std::string>& observer_table_columns();
std::string observer_table_csv(const Study& st, const CsvTable& map, const MachineOutcomes& machines);
std::string samples_csv(const Study& st, const std::vector<SampleDraw>& samples);
const std::string& instances_header();
// A finished instance's row of instances.csv (empty when it did not run);
// `sample` is its number, or "nominal" for the sensored run.
std::string instance_row(const Study& st, const std::string& label, const Cell& cell, std::size_t cell_index,
                         const std::string& sample, const InstanceResult& x);

// map.csv's rows say the drive worked nowhere: every sample of every
// observer was lost (diverged or at a limit) and no cell's sensored drive
// reached its point (the
// machine, control or sampling period is wrong, not an observer): maps of
// NaN, which a run reports as a failure instead of drawing.
bool drive_fails_everywhere(const CsvTable& map);

// Bytes a run of the study holds at its peak (one cell's results and record,
// every cell's map rows, the draws): a study is refused beyond memory.
double estimated_run_bytes(const Study& st);

// Shortest round-trip text of a double ("nan" for NaN): same bytes everywhere.
std::string number_text(double x);

}  // namespace imr::engine
