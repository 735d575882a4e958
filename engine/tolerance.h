// How far each error of a study may go alone, the others nominal, before a
// cell's linearized drive is no longer stable ([tolerance], imrobust
// linearize's tolerance.csv). The drive at an error is the one imrobust run
// builds for a sample whose every quantity is nominal but that one, so the
// linear and Monte Carlo tolerances describe the same drives.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/linear_scans.h"
#include "engine/samples.h"
#include "kernels/linear_path.h"

namespace imr::engine {

// One error of [tolerance] and the deviations searched from its nominal
// value (a ratio's relative error, a temperature in K, an inverter's or
// sensor's value), each way to `reach` half-widths of its [uncertainty]
// distribution, a ratio down to 0.05 of its nominal at most.
struct ToleranceError {
  Quantity q;
  double half_width;
  double lower_end, upper_end;  // signed deviations, lower_end < 0 < upper_end
  bool linearizable;            // a machine parameter (the inverter's and sensors' break rotational invariance)
};
std::vector<ToleranceError> tolerance_errors(const Study& st);
// The deviations of q that keep a machine a machine (a ratio, or the
// temperature's factor 1 + copper_alpha dT, at 0.05 of nominal or more) and
// an inverter's or sensor's value in its key's range.
struct DeviationBounds {
  double lo, hi;
};
DeviationBounds deviation_bounds(const Study& st, Quantity q);

// The drive of observer `obs` at `cell` with error q off its nominal by `e`
// (a plant error present from the start, also under uncertainty.step_at).
InstanceSpec tolerance_instance(const Study& st, const Cell& cell, std::size_t cell_index, const ObserverChoice& obs,
                                Quantity q, double e);

// One (cell, observer): the nominal linearization, and per error the slope
// of max Re(s) at nominal and its limit each way.
struct CellTolerance {
  LinearResult nominal;
  std::vector<double> slope;                          // d max_real / d e at nominal (NaN: not linearizable)
  std::vector<std::array<StabilityLimit, 2>> limits;  // [lower, upper]
};
LinearOptions tolerance_options(const Study& st);
// Why the study's nominal drive has no equilibrium to linearize about (a
// residual dead time, a threshold, current offsets, unequal sensor gains,
// noise or quantization break rotational invariance), or empty.
std::string linearization_obstacle(const Study& st);
CellTolerance linear_tolerance(const Study& st, const Cell& cell, std::size_t cell_index, const ObserverChoice& obs,
                               const DriveConfig& cfg, const std::vector<ToleranceError>& errors);

// The literature's curve: the smallest |omega_s| at which `torque` is held
// linearly stable with error q off by e (the others nominal), by the
// linearize headline's scan (engine/linear_scans.h), every point a full
// linearize (exact start, then the error), so a point is judged as
// linearize judges a cell.
Headline min_stable_omega_s(const Study& st, const ObserverChoice& obs, const DriveConfig& cfg, Quantity q, double e,
                            double torque, std::vector<double> speeds);
// The deviations of error `err` the curve is drawn at: tolerance.curve_steps
// each way to its ends, and 0.
std::vector<double> curve_deviations(const Study& st, const ToleranceError& err);
const std::vector<std::string>& tolerance_curve_columns();
std::string tolerance_curve_row(const Study& st, const ObserverChoice& obs, const ToleranceError& err, double e,
                                const Headline& c);

// tolerance.csv: its columns and the rows of one (cell, observer), one per
// error, each with its newline.
const std::vector<std::string>& tolerance_columns();
std::vector<std::string> tolerance_rows(const Study& st, const Cell& cell, const ObserverChoice& obs,
                                        const std::vector<ToleranceError>& errors, const CellTolerance& t);
// The unit of a deviation of q: "relative" (ratios), "K", "p.u." or "".
const char* deviation_unit(Quantity q);

}  // namespace imr::engine
