// The trace figure of one (observer, sample) run of imrobust simulate (and
// of a one-cell run), built from its series without drawing it, so that its
// panels and curves can be checked (tests/engine/linear_figures_test.cpp).
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "engine/figures/manifest_facts.h"
#include "plots/figure.h"

namespace imr::engine {

// `series(column)`: the run's values of a trace.csv column. The sensored
// reference's drive uses the plant's state, so its figure draws no
// estimates; s_omega's filtered value only for an observer with Remark 4's
// filter. `frozen_at` (s, finite): the lane diverged and was frozen then
// (instances.csv's decided_at) and its trace ends there, short of the
// horizon: every panel marks the time and the subtitle says so.
imr::plots::TraceFigure trace_figure(const ManifestFacts& facts, const std::string& label, const std::string& sample,
                                     const std::function<std::vector<double>(const char*)>& series,
                                     double frozen_at = std::numeric_limits<double>::quiet_NaN());

}  // namespace imr::engine
