// imrobust tune ([tune], issue 20): one observer's keys chosen within bounds
// by NLopt, the closed-loop linearization over the study's error box as the
// inner loop. A candidate is scored on every cell of the grid at every
// corner of the box (each uncertain machine quantity at its [uncertainty]
// half-width each way, together, and nominal), the drives as imrobust run
// builds them for such a draw; constraints up to rated speed (stable for
// every corner from 0.1 to 1 p.u. either way at +-rated torque, beyond the
// grid too) and at it (the speed bias, the speed estimate's noise gain).
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "engine/samples.h"

namespace imr::engine {

// One candidate's score. `objective` is what the optimizer minimizes: the
// study's objective, plus 10 and the constraints' relative excess where a
// constraint is broken (so any feasible candidate beats every infeasible one).
struct TuneScore {
  double objective = 0;
  double area = 0;             // unstable_area: the ramped fraction of the cells
  int unstable_cells = 0;      // cells where some corner is not stable (plain count)
  int cells = 0;               // cells within the drive's limits
  double headline_omega_s = 0; // headline: the smallest |omega_s| held over the box (NaN: none)
  double noise_gain = 0;       // at rated speed and torque, nominal model (NaN: not stable there)
  double rated_bias = 0;       // max |omega^ - omega| at rated speed, +-rated torque, over the box
  bool rated_stable = false;   // every corner stable at +-0.1 to +-1 p.u. (every 0.1), +-rated torque
  bool feasible = false;
};

// The linear inner loop of a study's [tune].
class TuneProblem {
 public:
  explicit TuneProblem(const Study& st);
  // The tuned observer with keys x (in [tune].keys' order).
  ObserverChoice observer_with(const std::vector<double>& x) const;
  // The study's own values of the keys (the start of the first local run).
  const std::vector<double>& study_values() const { return study_values_; }
  std::size_t corners() const { return corners_.size(); }
  // nullopt-like: a score with objective NaN when `stop` came first.
  TuneScore score(const std::vector<double>& x, const std::atomic<bool>* stop = nullptr) const;

 private:
  const Study& st_;
  std::size_t observer_ = 0;
  std::vector<int> key_index_;
  std::vector<double> study_values_;
  std::vector<Cell> cells_;
  std::vector<SampleDraw> corners_;  // [0]: nominal
};

struct TuneEvaluation {
  int index = 0, start = 0;  // in evaluation order; the local run it belongs to
  std::vector<double> x;
  TuneScore score;
  bool best_so_far = false;
};

// NLopt over `score` within [lower, upper] (spec.method, spec.starts,
// spec.evaluations), in the bounds' unit cube; the first local run starts
// at x0, the others at Halton points. `on_eval` sees every evaluation as it
// is made. Deterministic: the same spec, x0 and score give the same list.
struct TuneRun {
  std::vector<TuneEvaluation> evaluations;
  std::size_t best = 0;      // index of the best evaluation
  bool interrupted = false;  // `stop` came first (evaluations holds those made)
};
TuneRun optimize_keys(const TuneSpec& spec, const std::vector<double>& x0, std::uint64_t seed,
                      const std::function<TuneScore(const std::vector<double>&)>& score,
                      const std::function<void(const TuneEvaluation&)>& on_eval = {},
                      const std::atomic<bool>* stop = nullptr);

// tune.csv: one row per evaluation.
std::string tune_csv(const TuneSpec& spec, const TuneRun& run);

}  // namespace imr::engine
