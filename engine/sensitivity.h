// Which error drives instability: variance-based (Sobol) indices per
// (cell, observer) over the study's [uncertainty] distribution
// (tolerance.sobol_samples = N). Pick-freeze on the engine's own paired
// samples: A is samples 0..N-1 and B samples N..2N-1 of what run draws
// with 2N samples, and for every uncertain quantity i the design A_B(i),
// A with quantity i taken from B; N (d + 2) drives. Two outputs: the
// failure indicator (run's unstable) and the closed-loop growth rate
// max Re(s) of each drive's linearization. First-order indices by Saltelli
// et al. (2010), total by Jansen (1999), 95 % intervals by bootstrap of
// the N rows.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "engine/samples.h"

namespace imr::engine {

// The inputs: every quantity [uncertainty] draws (a half-width > 0), in
// quantity order.
std::vector<Quantity> sobol_inputs(const Study& st);

// A and B: draw_samples of the study with 2N samples, split.
struct SobolDesign {
  std::vector<SampleDraw> a, b;
  std::vector<Quantity> inputs;
};
SobolDesign sobol_design(const Study& st);
// Design point k of N (d + 2): A's rows, then B's, then A_B(i) for each i.
SampleDraw design_point(const SobolDesign& d, std::size_t k);
// The sample index whose noise the point's drive uses: A's row for A and
// A_B(i), N + row for B.
std::size_t design_sample(const SobolDesign& d, std::size_t k);

struct SobolIndex {
  double first = 0, first_lo = 0, first_hi = 0;
  double total = 0, total_lo = 0, total_hi = 0;
  bool significant = false;  // the total index's interval above 0
};
struct SobolOutput {
  bool defined = false;  // a variance > 0 and every point measured
  double mean = 0, variance = 0;
  int missing = 0;  // points without a value (no equilibrium to linearize about)
  std::vector<SobolIndex> index;  // per input
};

// The estimates from outputs f over the design (N (d + 2) values, NaN for
// a point without one), with `bootstrap` resamples of the rows keyed by
// `key`: deterministic for given inputs.
SobolOutput sobol_indices(const std::vector<double>& f, std::size_t n, std::size_t d, int bootstrap,
                          std::uint64_t key);

struct CellSensitivity {
  bool feasible = true;
  std::string growth_absent;  // why the growth rate has no indices ("" when it has)
  std::vector<double> failure, growth;  // per design point
  SobolOutput failure_indices, growth_indices;
};
// nullopt when `stop` came first.
std::optional<CellSensitivity> cell_sensitivity(const Study& st, const Cell& cell, std::size_t cell_index,
                                                std::size_t observer, const SobolDesign& design,
                                                const std::atomic<bool>* stop);

// sensitivity.csv: its columns and the rows of one (cell, observer), the
// failure's indices per input then the growth rate's, each with its newline.
const std::vector<std::string>& sensitivity_columns();
std::vector<std::string> sensitivity_rows(const Cell& cell, const ObserverChoice& obs,
                                          const SobolDesign& design, const CellSensitivity& s);

}  // namespace imr::engine
