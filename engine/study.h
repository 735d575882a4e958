// A study as plain records: what the TOML file says, validated once, with
// every default filled in. Nothing here knows about lanes or threads.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kernels/instance.h"
#include "kernels/observers.h"

namespace imr::engine {

// One problem in a study, located in its source (a file, or a --set override).
struct StudyIssue {
  std::string source;  // file path, or "--set[N]"
  int line = 0, column = 0;
  std::string key;     // dotted path, empty when the file as a whole is at fault
  std::string reason;
  std::string text() const;  // FILE:LINE:COL: key 'a.b': reason
};

// Thrown by load_study with every problem found, so a user fixes them in one go.
struct StudyError : std::runtime_error {
  std::vector<StudyIssue> issues;
  explicit StudyError(std::vector<StudyIssue> all);
};

// A distribution for one uncertain quantity. Ratio quantities (machine
// parameters) are drawn as a multiplier around 1; additive ones (temperature,
// inverter, sensors) as an offset around their nominal value.
struct Distribution {
  enum class Kind { none, fixed, uniform, normal, list };
  Kind kind = Kind::none;
  double value = 0;     // fixed: the ratio (ratio quantities) or the value (additive)
  double spread = 0;    // uniform: half width (relative or absolute); normal: sigma
  double truncate = 3;  // normal: truncated at this many sigmas
  std::vector<double> values;  // list: used in sample order, cycling
};

// The quantities a sample perturbs, in a fixed order (the order fixes the
// random streams, so appending keeps existing draws).
enum class Quantity {
  Rs, Rr, Lm, Lsigma_s, Lsigma_r, J, temperature,
  dead_voltage, compensation, threshold, r_on, dc_gain_error,
  offset_a, offset_b, gain_a, gain_b,
  count
};
inline constexpr int kQuantityCount = int(Quantity::count);

// Every uncertain quantity, once: its key under [uncertainty], how it is
// drawn, the values its nominal key (and so every draw) may take, and where
// it lives in the drive. Study loading, the draws, the instances and
// samples.csv all read this table.
struct QuantityInfo {
  Quantity q;
  const char* key;  // under [uncertainty], e.g. "inverter.dead_voltage"
  // ratio: a factor on the machine's parameter (model/plant); temperature:
  // the winding's rise in K; additive: a value around its nominal key.
  enum class Kind { ratio, temperature, additive } kind;
  double lo = 0, hi = 0;  // additive: the closed range of the nominal key and every draw
  double InverterParams<double>::*inverter = nullptr;  // or
  double SensorParams<double>::*sensor = nullptr;
};
const QuantityInfo& quantity_info(Quantity q);
inline const char* quantity_key(Quantity q) { return quantity_info(q).key; }
inline bool is_ratio_quantity(Quantity q) { return quantity_info(q).kind == QuantityInfo::Kind::ratio; }

struct ObserverChoice {
  std::string label;
  int observer = 0;        // its index in kernels/observers.h's list
  ObserverKeyValues keys{};  // its key values in force, in the order of its keys
  // What the observer's step sees of the measured current (kernels/README.md, "The observer step").
  ObserverCurrent current_input = DriveConfig{}.observer_current;
};

enum class StartKind { operating_point, standstill };
enum class SpeedAxis { rotor, stator_frequency };
enum class Precision { f64, f32 };
enum class Sampling { random, lhs };

// `imrobust linearize`: [linear] and its sweeps (one parameter, or several
// moved together, along a list of values at one operating point).
struct LinearSweep {
  std::vector<std::string> params;  // SweepParam names: speed, torque, k_c, c_alpha, ...
  std::vector<double> values;
  double speed = 0, torque = 0;     // the operating point of the sweep
  std::string observer;             // label of the observer it applies to; empty: every observer
};
// [[linear.tf]]: the adaptation loop's frequency response at one operating point.
struct LinearTfPoint {
  double speed = 0, torque = 0;
  double w_min = 1e-3, w_max = 10;  // rad per p.u. time, log-spaced
  int steps = 121;
  std::string observer;  // empty: every observer
};
// [[linear.mismatch]]: the equilibrium's speed error along each model/plant ratio.
struct LinearMismatch {
  double speed = 0, torque = 0;
  bool closed_loop = true;          // analysis: "closed_loop" (default: it predicts the sensorless drive) or "estimator"
  std::vector<std::string> params;  // SweepParam ratio names
  std::vector<double> values;       // the ratios
  std::string observer;
};
// [linear.headline]: the smallest |omega_s| at which `torque` is held
// linearly stable for every model error of the tolerance set (Rs, Rr, Lm,
// the leakages each at 1 -+ its fraction, the corners and the nominal
// point), speeds scanned from speed_from down to speed_to.
struct LinearHeadlineSpec {
  double torque = -0.74;  // rated regenerating torque of the paper's machine, p.u.
  double speed_from = 0.6, speed_to = -0.1, speed_step = 0.0025;
  double Rs = 0.1, Rr = 0.1, Lm = 0.05, Lsigma = 0;
};
// [tolerance] (imrobust tolerance): per cell and observer, how far each
// error of the study may go, the others nominal, before the linearized
// drive is no longer stable (engine/tolerance.h).
struct ToleranceSpec {
  std::vector<int> errors;  // Quantity indices; default every uncertain quantity of [uncertainty]
  double reach = 5;         // searched to reach x the error's half-width in [uncertainty], each way
  int steps = 20;           // continuation steps over the reach, each way
  double accuracy = 1e-3;   // the limit located to this fraction of the half-width
  bool closed_loop = true;  // tolerance.analysis
  int curve_steps = 10;     // the min |omega_s| curve: deviations each way (0: no curve)
  bool monte_carlo = false;  // also by simulation: tolerance_mc.csv (engine/mc_tolerance.h)
  double level = 0.5;        // Monte Carlo: the largest p_unstable still tolerated
  bool others_sampled = false;  // Monte Carlo: the other errors drawn from [uncertainty] (else nominal)
  bool box = true;              // Monte Carlo: also the largest scale of the whole [uncertainty] box
  int sobol_samples = 0;        // Sobol indices: N base samples (0: none), engine/sensitivity.h
  int bootstrap = 300;          // Sobol indices: bootstrap resamples for the intervals
  std::vector<double> tornado;  // [speed, torque]: the cell whose tornado chart is drawn (empty: none)
};
struct LinearStudy {
  LinearHeadlineSpec headline;
  bool closed_loop = false;  // linear.analysis: "estimator" (default) or "closed_loop"
  double tolerance = 0;      // classification band on max Re(s), 1/(p.u. time); 0: each cell's accuracy
  bool monte_carlo = false;  // linear.monte_carlo: every cell also over the [mc] samples of [uncertainty]
  std::vector<LinearSweep> sweeps;
  std::vector<LinearTfPoint> tf;
  std::vector<LinearMismatch> mismatch;
};

// [tune] (imrobust tune): one observer's keys within bounds, chosen by NLopt
// on the closed-loop linearization over the study's error box (engine/tune.h).
struct TuneSpec {
  std::string observer;                  // label; empty: the study's only observer
  std::vector<std::string> keys;         // observer keys (numbers)
  std::vector<double> lower, upper;      // per key
  enum class Objective { unstable_area, headline } objective = Objective::unstable_area;
  enum class Method { sbplx, neldermead, cobyla, bobyqa, direct, crs2 } method = Method::sbplx;
  int starts = 3;                        // local runs: the study's values, then scattered points
  int evaluations = 150;                 // over all starts
  double band = 0.005;                   // the area's ramp on max Re(s), 1/(p.u. time)
  double max_noise_gain = 0;             // 0: no constraint
  double max_bias = 0;                   // 0: no constraint
  bool check = true;                     // Monte Carlo of the winner and the study's values
};

// [adaptive]: sampling that stops where the answer is decided.
struct AdaptiveSpec {
  bool sequential = false;           // per (cell, observer): rounds until the exact interval is decided
  int round = 8;                     // samples per round, at most mc.samples (the loader sees to it); a key, not the lane width
  std::vector<double> levels{0.5};   // decision levels of p_unstable, each in (0, 1)
  int coarse = 0;                    // > 0: start from every 2^coarse-th speed and torque and refine (engine/refine.h)
};

struct Study {
  std::string name;
  std::string description;
  std::string source;  // the file it came from ("<built-in default>" for the embedded one)
  double omega_base = 2 * 3.14159265358979323846 * 50;  // rad/s; p.u. time = omega_base * t

  MachineParams<double> machine;  // p.u. (converted once if given in SI)
  ControllerParams<double> control;
  ControlMode mode = ControlMode::dynamometer;
  InverterParams<double> inverter;
  SensorParams<double> sensors;
  std::vector<ObserverChoice> observers;

  Distribution uncertainty[kQuantityCount];
  bool perturb_model = true;  // false: the plant is perturbed, the model stays nominal
  // The plant's errors applied at this sample instead of from the start
  // (uncertainty.step_at; -1: from the start, the plant side only).
  long plant_step_at = -1;
  double copper_alpha = 0.00393;

  std::vector<double> grid_speed, grid_torque;  // as written (grid_speed may be stator frequency, see speed_axis)
  SpeedAxis speed_axis = SpeedAxis::rotor;

  int samples = 16;
  std::uint64_t seed = 1;
  Sampling sampling = Sampling::random;
  AdaptiveSpec adaptive;

  StartKind start = StartKind::operating_point;
  double init_speed_error = 0.02, init_flux_error = 0.02;
  std::vector<ProfilePoint> speed_shape, torque_shape;  // p.u. time, factor of the cell's value

  double duration_s = 2.0;
  double Ts_s = 150e-6;
  long steps = 0;              // duration / Ts
  double window = 0.25;        // final fraction of the horizon the metrics see
  DriveConfig base_config;     // plant method, sub-steps, Ts, diverge threshold, current feedback
  Precision precision = Precision::f64;
  int lanes = 8;               // run.lanes unless given: 8 in double, 16 in float (engine/study_schema.cpp)

  OutcomeThresholds thresholds;
  double feasible_torque = 0.05, feasible_speed = 0.05;

  bool write_instances = true;
  bool render = true;
  int trace_every = 10;

  LinearStudy linear;
  ToleranceSpec tolerance;
  TuneSpec tune;

  nlohmann::json resolved;   // the study with every default filled in, presets expanded
  nlohmann::json overrides;  // the --set strings as given
};

// Reads, overrides and validates; throws StudyError listing every problem.
// `text` replaces reading `path` when given (the built-in default study).
Study load_study(const std::string& path, const std::vector<std::string>& overrides,
                 const std::optional<std::string>& text = std::nullopt);

// The built-in default study (studies/default.toml, embedded at build time).
const std::string& default_study_text();

}  // namespace imr::engine
