// The map and mismatch figures of imrobust linearize, built from a result
// directory's CSVs and manifest.json without drawing them, so that their
// titles, layout and values can be checked (tests/engine/linear_figures_test.cpp).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "plots/figure.h"

namespace imr::engine {

struct LinearFigure {
  std::string file;  // linear_class.png, linear_mc.png, linear_map.png, linear_map_LABEL.png
  imr::plots::MapFigure figure;
  imr::plots::ImageOptions options;
};

// Empty without linear_map.csv (or with fewer than two speeds or torques).
std::vector<LinearFigure> linear_map_figures(const std::filesystem::path& dir);

// tolerance_ERROR.png of imrobust tolerance, one per linearizable error,
// and tolerance_mc_ERROR.png (tolerance.monte_carlo, every error and the
// box); none without the CSVs (or with fewer than two speeds or torques).
std::vector<LinearFigure> tolerance_figures(const std::filesystem::path& dir);

// estimation_error_MISMATCH_LABEL.png of each [linear.mismatch]; empty without estimation_error.csv.
struct LinearTraceFigure {
  std::string file;
  imr::plots::TraceFigure figure;
};
std::vector<LinearTraceFigure> estimation_error_figures(const std::filesystem::path& dir);

// dominant_error_failure.png and dominant_error_growth.png from
// sensitivity.csv: per cell the error with the largest total Sobol index
// among the significant ones (blank where none is); none without the CSV
// (or with fewer than two speeds or torques).
std::vector<LinearFigure> dominant_error_figures(const std::filesystem::path& dir);
// tornado_<observer>_<speed>_<torque>.png: a cell's first-order and total
// indices of both outputs with their intervals, for the cells the
// manifest's tolerance.sensitivity.tornado lists.
struct LinearBarFigure {
  std::string file;
  imr::plots::BarFigure figure;
};
std::vector<LinearBarFigure> tornado_figures(const std::filesystem::path& dir);

// compare.png of imrobust compare: A's p_unstable minus B's per cell,
// diverging about 0, the cells significant at FDR 0.05 outlined; none
// without compare.csv (or with fewer than two speeds or torques).
std::vector<LinearFigure> compare_figures(const std::filesystem::path& dir);

// tolerance_curve_ERROR.png of imrobust tolerance; empty without tolerance_curve.csv.
std::vector<LinearTraceFigure> tolerance_curve_figures(const std::filesystem::path& dir);

// tune_convergence.png of imrobust tune: each feasible evaluation's
// objective and the best so far against the evaluation; empty without tune.csv.
std::vector<LinearTraceFigure> tune_figures(const std::filesystem::path& dir);

}  // namespace imr::engine
