// imrobust linearize: kernels/linear.h over the study's grid (every observer,
// every cell) and along its sweeps. Every cell, sweep, [[linear.tf]] and
// [[linear.mismatch]] point and each observer's headline scan is one task,
// and each finished task one sealed record of DIR/linear.jsonl (run's
// machinery: engine/records.h, engine/cmd/record_dir.h); the files are written
// from the records in task order (observer, torque, speed; sweep, observer,
// value, eigenvalue), so they are byte-identical for any number of threads,
// after a resume and after merging shards.
#include "engine/cmd/linearize.h"
#include "engine/durable.h"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <complex>
#include <iostream>
#include <limits>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include "engine/cmd/commands.h"
#include "engine/cmd/images.h"
#include "engine/csv_table.h"
#include "engine/linear_scans.h"
#include "engine/map.h"
#include "engine/mc_tolerance.h"
#include "engine/sensitivity.h"
#include "engine/out_dir.h"
#include "engine/output.h"
#include "engine/pipeline.h"
#include "engine/cmd/record_dir.h"
#include "engine/records.h"
#include "engine/figures/render.h"
#include "engine/samples.h"
#include "engine/study.h"
#include "engine/tolerance.h"
#include "kernels/linear.h"

namespace imr::engine {

namespace fs = std::filesystem;

const std::vector<std::string>& linear_map_columns() {
  static const std::vector<std::string> cols = {
      "speed",     "torque",        "max_real", "max_real_tol", "spectral_radius", "class",     "speed_bias",
      "least_damping", "omega_s",   "dc_sign",  "observer",        "omega",         "omega_hat",
      "dc_gain",   "least_damping_freq", "torque_e", "equilibrium", "newton_iterations", "n_eig"};
  return cols;
}

const std::vector<std::string>& linear_mc_columns() {
  static const std::vector<std::string> cols = {"mc_samples", "mc_unstable", "mc_not_stable", "mc_no_equilibrium",
                                                "mc_max_real"};
  return cols;
}

const std::vector<std::string>& adaptation_tf_columns() {
  static const std::vector<std::string> cols = {"tf", "observer", "speed", "torque", "w", "re_g", "im_g", "abs_g",
                                                "phase_deg", "dc_gain", "class", "max_real", "speed_bias"};
  return cols;
}

const std::vector<std::string>& estimation_error_columns() {
  static const std::vector<std::string> cols = {"mismatch", "observer", "param", "ratio", "speed", "torque",
                                                "class", "equilibrium", "speed_bias", "omega_hat", "max_real",
                                                "dc_sign", "analysis"};
  return cols;
}

const std::vector<std::string>& spectra_columns() {
  static const std::vector<std::string> cols = {"sweep", "observer", "param", "value", "index", "re_s", "im_s",
                                                "re_z", "im_z", "speed", "torque", "max_real", "class",
                                                "speed_bias", "dc_sign"};
  return cols;
}

namespace {

SweepParam sweep_param_of(const std::string& n) {
  const int k = sweep_param_index(n);
  if (k < 0) throw std::runtime_error("unknown sweep parameter " + n);  // the study loader refuses it first
  return SweepParam(k);
}

// The nominal drive of an observer: the study's machine (model = plant),
// controller, inverter and sensors, the observer's gains. Linearization has
// no samples: model errors enter through Rs_ratio.. sweeps.
InstanceSpec nominal_instance(const Study& st, const ObserverChoice& obs) {
  InstanceSpec spec = base_instance(st);
  spec.observer = obs.observer;
  spec.observer_keys = obs.keys;
  spec.p.sensored = 0;
  return spec;
}

LinearOptions options_of(const Study& st) {
  LinearOptions o;
  o.analysis = st.linear.closed_loop ? Analysis::closed_loop : Analysis::estimator;
  o.tol = st.linear.tolerance;
  return o;
}

struct SweepTask {
  std::size_t sweep, observer;
  double value;
};

// One cell under parameter Monte Carlo: how many of the study's samples
// (engine/samples.h draw_samples, the same paired draws as imrobust run) are
// in each class, and the worst growth rate among those with eigenvalues.
struct McCell {
  int samples = 0, unstable = 0, not_stable = 0, no_equilibrium = 0;
  double max_real = -std::numeric_limits<double>::infinity();
};

struct TfTask {
  std::size_t tf, observer;
};
struct MismatchTask {
  std::size_t mismatch, observer, param;
  double ratio;
};

std::string csv_header(const std::vector<std::string>& cols) {
  std::string s;
  for (std::size_t k = 0; k < cols.size(); ++k) s += (k ? "," : "") + cols[k];
  return s + "\n";
}

// A value the point does not have (no equilibrium) is an empty field.
std::string maybe(bool have, double x) { return have ? number_text(x) : std::string(); }

std::vector<double> log_spaced(double lo, double hi, int steps) {
  std::vector<double> w(static_cast<std::size_t>(steps));
  for (int k = 0; k < steps; ++k) w[std::size_t(k)] = lo * std::pow(hi / lo, double(k) / double(steps - 1));
  return w;
}

// One row of linear_map.csv (with its newline): observer o at cell c, with
// the Monte Carlo columns when `mc` is given.
std::string map_row(const Study& st, const Cell& cell, std::size_t o, const LinearResult& r, const McCell* mc) {
  const auto n = number_text;
  // Without an equilibrium the spectrum is the analytic warm start's
  // (kernels/linear.h), if it has one (none beyond the limits), and what
  // only an equilibrium has is empty.
  const bool eq = r.equilibrium, spec = r.n_eig > 0;
  std::string s = n(cell.speed_given) + "," + n(cell.torque) + "," + maybe(spec, r.max_real) + "," +
       maybe(eq && std::isfinite(r.tolerance), r.tolerance) + "," + maybe(spec, r.spectral_radius) + "," + linear_class_name(r.cls) + "," + maybe(eq, r.speed_bias) + "," +
       maybe(spec, r.least_damping) + "," + maybe(eq, r.omega_s) + "," + (eq ? std::to_string(r.dc_sign) : "") +
       "," + st.observers[o].label + "," + n(cell.omega) + "," + maybe(eq, r.omega_hat) + "," +
       maybe(eq, r.dc_gain) + "," + maybe(spec, r.least_damping_freq) + "," + maybe(eq, r.torque) + "," +
       (eq ? "1" : "0") + "," +
       std::to_string(r.newton_iterations) + "," + std::to_string(r.n_eig);
  if (mc) {
    const McCell& m = *mc;
    const double k = m.samples > 0 ? 1.0 / m.samples : 0.0;
    // The comma apart: GCC 12 warns (-Wrestrict, a false positive) on
    // "literal" + std::string&&.
    s += ',';
    s += std::to_string(m.samples) + "," + n(m.unstable * k) + "," + n(m.not_stable * k) + "," +
         n(m.no_equilibrium * k) + "," + maybe(std::isfinite(m.max_real), m.max_real);
  }
  return s + "\n";
}

// The rows of adaptation_tf.csv of one [[linear.tf]] point and observer
// (none without an equilibrium).
std::vector<std::string> tf_rows(const Study& st, const TfTask& t, const LinearResult& r,
                                 const std::vector<std::complex<double>>& g) {
  std::vector<std::string> rows;
  const auto n = number_text;
  const LinearTfPoint& p = st.linear.tf[t.tf];
  const std::vector<double> w = log_spaced(p.w_min, p.w_max, p.steps);
  for (std::size_t k = 0; k < g.size(); ++k)
    rows.push_back(std::to_string(t.tf) + "," + st.observers[t.observer].label + "," + n(p.speed) + "," +
         n(p.torque) + "," + n(w[k]) + "," + n(g[k].real()) + "," + n(g[k].imag()) + "," +
         n(std::abs(g[k])) + "," + n(std::arg(g[k]) * 180 / 3.14159265358979323846) + "," + n(r.dc_gain) +
         "," + linear_class_name(r.cls) + "," + n(r.max_real) + "," + n(r.speed_bias) + "\n");
  return rows;
}

// The row of estimation_error.csv of one [[linear.mismatch]] point.
std::string mismatch_row(const Study& st, const MismatchTask& t, const LinearResult& r) {
  const auto n = number_text;
  const LinearMismatch& m = st.linear.mismatch[t.mismatch];
  const bool eq = r.equilibrium;
  return std::to_string(t.mismatch) + "," + st.observers[t.observer].label + "," +
         m.params[t.param] + "," + n(t.ratio) + "," + n(m.speed) + "," + n(m.torque) + "," +
         linear_class_name(r.cls) + "," + (eq ? "1" : "0") + "," + maybe(eq, r.speed_bias) + "," +
         maybe(eq, r.omega_hat) + "," + maybe(r.n_eig > 0, r.max_real) + "," + (eq ? std::to_string(r.dc_sign) : "") +
         "," + (m.closed_loop ? "closed_loop" : "estimator") + "\n";
}

std::string sweep_param_text(const LinearSweep& w) {
  std::string param;
  for (const std::string& p : w.params) param += (param.empty() ? "" : "+") + p;
  return param;
}

// The rows of spectra.csv of one sweep point: one per eigenvalue.
std::vector<std::string> spectra_rows(const Study& st, const SweepTask& t, const LinearResult& r,
                                      const OperatingPoint& op) {
  std::vector<std::string> rows;
  const auto n = number_text;
  const std::string param = sweep_param_text(st.linear.sweeps[t.sweep]);
  for (int k = 0; k < r.n_eig; ++k)
    rows.push_back(std::to_string(t.sweep) + "," + st.observers[t.observer].label + "," + param + "," +
         n(t.value) + "," + std::to_string(k) + "," + n(r.s[k].real()) + "," + n(r.s[k].imag()) + "," +
         n(r.z[k].real()) + "," + n(r.z[k].imag()) + "," + n(op.speed) + "," + n(op.torque) + "," +
         n(r.max_real) + "," + linear_class_name(r.cls) + "," + n(r.speed_bias) + "," + std::to_string(r.dc_sign) +
         "\n");
  return rows;
}

}  // namespace

// "Rs, Rr of the model +-10 %, Lm +-5 % (8 corners and the nominal point)".
static std::string tolerance_set_text(const LinearHeadlineSpec& h) {
  std::vector<std::pair<std::string, double>> groups;  // names sharing a fraction, in order
  for (const auto& [name, d] : {std::pair{"Rs", h.Rs}, {"Rr", h.Rr}, {"Lm", h.Lm}, {"Lsigma", h.Lsigma}}) {
    if (d == 0) continue;
    if (!groups.empty() && groups.back().second == d)
      groups.back().first += std::string(", ") + name;
    else
      groups.emplace_back(name, d);
  }
  std::string s;
  for (std::size_t k = 0; k < groups.size(); ++k)
    s += (k ? ", " : "") + groups[k].first + (k == 0 ? " of the model" : "") + " +-" +
         number_text(groups[k].second * 100) + " %";
  if (groups.empty()) return "the nominal model only";
  const int given = (h.Rs > 0) + (h.Rr > 0) + (h.Lm > 0) + (h.Lsigma > 0);
  return s + " (" + std::to_string(1 << given) + " corners and the nominal point)";
}

// linearize's final files besides manifest.json (the contract's list).
static const std::vector<std::string>& linearize_files() {
  static const std::vector<std::string> files = {"linear_map.csv", "spectra.csv", "estimation_error.csv",
                                                 "adaptation_tf.csv"};
  return files;
}

namespace {

// Every task of a study, numbered in the order of the files: the map cells
// (observer-major, then torque, speed), the sweep points (sweep, observer,
// value), the [[linear.tf]] points, the [[linear.mismatch]] points, then one
// headline scan per observer. A task is one record of DIR/linear.jsonl.
// imrobust tolerance's tasks are every (observer, cell)'s tolerance
// (observer-major, as the map), then the curve's points (observer, error,
// deviation), then with tolerance.monte_carlo every (observer, cell)'s
// simulated tolerance and with tolerance.sobol_samples its Sobol indices,
// recorded in DIR/tolerance.jsonl.
enum class TaskKind { map, sweep, tf, mismatch, headline, tolerance, curve, mc, sobol };

struct CurveTask {
  std::size_t observer, error;  // error: index into LinearPlan::errors
  double deviation;
};

struct LinearPlan {
  bool tolerance = false;  // imrobust tolerance's plan (only tolerance tasks)
  std::vector<Cell> cells;
  std::size_t n_obs = 0, n_cells = 0;
  std::vector<SweepTask> sweeps;
  std::vector<TfTask> tfs;
  std::vector<MismatchTask> mms;
  std::vector<CurveTask> curves;
  std::vector<ToleranceError> errors;  // tolerance: [tolerance]'s errors
  std::size_t n_tol_end = 0, n_curve_end = 0, n_mc_end = 0;  // tolerance: cells, curve, simulated, then Sobol
  std::size_t n_map = 0, n_sw_end = 0, n_tf_end = 0, n_mm_end = 0, n_tasks = 0;
  TaskKind kind(std::size_t k) const {
    if (tolerance)
      return k < n_tol_end     ? TaskKind::tolerance
             : k < n_curve_end ? TaskKind::curve
             : k < n_mc_end    ? TaskKind::mc
                               : TaskKind::sobol;
    return k < n_map ? TaskKind::map
           : k < n_sw_end ? TaskKind::sweep
           : k < n_tf_end ? TaskKind::tf
           : k < n_mm_end ? TaskKind::mismatch
                          : TaskKind::headline;
  }
};

LinearPlan plan_tasks(const Study& st, bool tolerance) {
  LinearPlan p;
  p.tolerance = tolerance;
  p.cells = make_cells(st);
  p.n_obs = st.observers.size();
  p.n_cells = p.cells.size();
  if (tolerance) {
    p.n_tol_end = p.n_obs * p.n_cells;
    p.errors = tolerance_errors(st);
    if (st.tolerance.curve_steps > 0)
      for (std::size_t o = 0; o < p.n_obs; ++o)
        for (std::size_t e = 0; e < p.errors.size(); ++e)
          if (p.errors[e].linearizable)
            for (double d : curve_deviations(st, p.errors[e])) p.curves.push_back({o, e, d});
    p.n_curve_end = p.n_tol_end + p.curves.size();
    p.n_mc_end = p.n_curve_end + (st.tolerance.monte_carlo ? p.n_obs * p.n_cells : 0);
    p.n_tasks = p.n_mc_end + (st.tolerance.sobol_samples > 0 ? p.n_obs * p.n_cells : 0);
    return p;
  }
  // Sweep tasks: sweep-major, then observer, then value.
  for (std::size_t w = 0; w < st.linear.sweeps.size(); ++w)
    for (std::size_t o = 0; o < p.n_obs; ++o) {
      const LinearSweep& sw = st.linear.sweeps[w];
      if (!sw.observer.empty() && sw.observer != st.observers[o].label) continue;
      for (double v : sw.values) p.sweeps.push_back({w, o, v});
    }
  const auto applies = [&](const std::string& label, std::size_t o) {
    return label.empty() || label == st.observers[o].label;
  };
  for (std::size_t t = 0; t < st.linear.tf.size(); ++t)
    for (std::size_t o = 0; o < p.n_obs; ++o)
      // The adaptation loop's transfer function is of the paper's speed laws.
      if (applies(st.linear.tf[t].observer, o) && has_adaptation_tf(st.observers[o].observer)) p.tfs.push_back({t, o});
  for (std::size_t m = 0; m < st.linear.mismatch.size(); ++m)
    for (std::size_t o = 0; o < p.n_obs; ++o)
      if (applies(st.linear.mismatch[m].observer, o))
        for (std::size_t q = 0; q < st.linear.mismatch[m].params.size(); ++q)
          for (double v : st.linear.mismatch[m].values) p.mms.push_back({m, o, q, v});
  p.n_map = p.n_obs * p.n_cells;
  p.n_sw_end = p.n_map + p.sweeps.size();
  p.n_tf_end = p.n_sw_end + p.tfs.size();
  p.n_mm_end = p.n_tf_end + p.mms.size();
  p.n_tasks = p.n_mm_end + p.n_obs;
  return p;
}

// A double as text that reads back to the same bits' value (number_text
// but for the sign of zero), for the headline's numbers.
std::string exact_text(double x) {
  if (!std::isfinite(x)) return number_text(x);
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

[[noreturn]] void fail(const std::string& why) { throw std::runtime_error(why); }

double number_of(const std::string& s, const char* what) {
  double v = 0;
  const char* b = s.data();
  const auto r = std::from_chars(b, b + s.size(), v);
  if (s.empty() || r.ec != std::errc() || r.ptr != b + s.size()) fail(std::string(what) + " = '" + s + "' (not a number)");
  return v;
}

bool is_number_text(const std::string& s) {
  double v;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool is_integer_text(const std::string& s) {
  long long v;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool is_class_name(const std::string& s) {
  for (int k = 0; k < kLinearClassCount; ++k)
    if (s == linear_class_name(LinearClass(k))) return true;
  return false;
}

// One task's record, as read back and checked.
struct LinearRecord {
  bool has = false;
  std::vector<std::string> rows;  // the CSV rows as printed, with their newlines
  std::string cls;                // the class (map, sweep, tf and mismatch tasks)
  Headline headline;              // headline tasks
};
struct LinearRecordSet {
  std::vector<LinearRecord> recs;  // per task
  std::size_t count = 0;
};

// A record's CSV row: its fields, `n` of them, and every field that is not
// one of `text` (field indices) a number, an integer or empty.
std::vector<std::string> checked_fields(const std::string& row, std::size_t n, const char* file,
                                        const std::vector<std::size_t>& text) {
  if (row.empty() || row.back() != '\n') fail(std::string(file) + " row without its newline");
  const std::string line = row.substr(0, row.size() - 1);
  if (line.find('\n') != std::string::npos || line.find('\r') != std::string::npos)
    fail(std::string(file) + " row holding a line break");
  std::vector<std::string> f = split_csv_line(line);
  if (f.size() != n)
    fail(std::string(file) + " row of " + std::to_string(f.size()) + " fields, not " + std::to_string(n));
  for (std::size_t k = 0; k < n; ++k)
    if (std::find(text.begin(), text.end(), k) == text.end() && !f[k].empty() && !is_number_text(f[k]) &&
        f[k] != "nan" && f[k] != "inf" && f[k] != "-inf")
      fail(std::string(file) + " row with field " + std::to_string(k + 1) + " = '" + f[k] + "' (not a number)");
  return f;
}

void expect_field(const std::vector<std::string>& f, std::size_t k, const std::string& want, const char* file,
                  const char* what) {
  if (f[k] != want) fail(std::string(file) + " row with " + what + " '" + f[k] + "', not the task's '" + want + "'");
}

// A record line of linear.jsonl checked against the study's tasks: its
// seal, study id and task index, and every row's fields (their number,
// numbers where numbers belong, and the task's own observer, point, sweep,
// value, frequency and class as printed). Throws std::runtime_error with the
// reason; returns the task index and the record.
std::size_t check_linear_record(const std::string& line, const Study& st, const LinearPlan& p, const std::string& id,
                                LinearRecord& out) {
  const nlohmann::json j = nlohmann::json::parse(unsealed_json(line), nullptr, false);
  if (!j.is_object()) fail("not JSON");
  const auto study = j.find("study");
  if (study == j.end() || !study->is_string() || *study != id) fail("not a record of this study (id " + id + ")");
  const auto task = j.find("task");
  if (task == j.end() || !task->is_number_unsigned() || task->get<std::size_t>() >= p.n_tasks)
    fail("no task index of 0 to " + std::to_string(p.n_tasks - 1));
  const std::size_t k = task->get<std::size_t>();
  LinearRecord r;
  r.has = true;
  const TaskKind kind = p.kind(k);
  if (kind == TaskKind::headline) {
    const auto h = j.find("headline");
    if (h == j.end() || !h->is_object()) fail("a headline task without its headline");
    try {
      r.headline.found = h->at("found").get<bool>();
      r.headline.speed = number_of(h->at("speed").get<std::string>(), "headline speed");
      r.headline.omega_s = number_of(h->at("omega_s").get<std::string>(), "headline omega_s");
      r.headline.first_failure = number_of(h->at("first_failure").get<std::string>(), "headline first_failure");
      r.headline.cells = h->at("cells").get<int>();
    } catch (const nlohmann::json::exception& e) {
      fail(std::string("a headline that is not the engine's (") + e.what() + ")");
    }
    if (r.headline.cells < 0) fail("a headline of " + std::to_string(r.headline.cells) + " cells");
    out = std::move(r);
    return k;
  }
  // A simulated tolerance has no linear class.
  if (kind != TaskKind::mc && kind != TaskKind::sobol) {
    const auto cls = j.find("class");
    if (cls == j.end() || !cls->is_string() || !is_class_name(cls->get<std::string>())) fail("no linear class");
    r.cls = cls->get<std::string>();
  }
  const auto rows = j.find("rows");
  if (rows == j.end() || !rows->is_array()) fail("no rows");
  for (const nlohmann::json& x : *rows) {
    if (!x.is_string()) fail("a row that is not text");
    r.rows.push_back(x.get<std::string>());
  }
  const auto n = number_text;
  switch (kind) {
    case TaskKind::map: {
      if (r.rows.size() != 1) fail("not one linear_map.csv row");
      const std::size_t o = k / p.n_cells, c = k % p.n_cells;
      const std::size_t cols = linear_map_columns().size() + (st.linear.monte_carlo ? linear_mc_columns().size() : 0);
      const auto f = checked_fields(r.rows[0], cols, "linear_map.csv", {5, 10});
      if (f[0] != n(p.cells[c].speed_given) || f[1] != n(p.cells[c].torque) || f[11] != n(p.cells[c].omega))
        fail("linear_map.csv row of the point (" + f[0] + ", " + f[1] + "), not task " + std::to_string(k) + "'s (" +
             n(p.cells[c].speed_given) + ", " + n(p.cells[c].torque) + ")");
      expect_field(f, 10, st.observers[o].label, "linear_map.csv", "observer");
      expect_field(f, 5, r.cls, "linear_map.csv", "class");
      if (f[16] != "0" && f[16] != "1") fail("linear_map.csv row with equilibrium '" + f[16] + "'");
      if (!is_integer_text(f[17]) || !is_integer_text(f[18])) fail("linear_map.csv row without its counts");
      if (st.linear.monte_carlo) expect_field(f, 19, std::to_string(st.samples), "linear_map.csv", "mc_samples");
      break;
    }
    case TaskKind::sweep: {
      const SweepTask& t = p.sweeps[k - p.n_map];
      for (std::size_t e = 0; e < r.rows.size(); ++e) {
        const auto f = checked_fields(r.rows[e], spectra_columns().size(), "spectra.csv", {1, 2, 12});
        expect_field(f, 0, std::to_string(t.sweep), "spectra.csv", "sweep");
        expect_field(f, 1, st.observers[t.observer].label, "spectra.csv", "observer");
        expect_field(f, 2, sweep_param_text(st.linear.sweeps[t.sweep]), "spectra.csv", "param");
        expect_field(f, 3, n(t.value), "spectra.csv", "value");
        expect_field(f, 4, std::to_string(e), "spectra.csv", "index");
        expect_field(f, 12, r.cls, "spectra.csv", "class");
      }
      break;
    }
    case TaskKind::tf: {
      const TfTask& t = p.tfs[k - p.n_sw_end];
      const LinearTfPoint& q = st.linear.tf[t.tf];
      if (!r.rows.empty() && r.rows.size() != std::size_t(q.steps))
        fail("adaptation_tf.csv rows: " + std::to_string(r.rows.size()) + ", not " + std::to_string(q.steps));
      const std::vector<double> w = log_spaced(q.w_min, q.w_max, q.steps);
      for (std::size_t e = 0; e < r.rows.size(); ++e) {
        const auto f = checked_fields(r.rows[e], adaptation_tf_columns().size(), "adaptation_tf.csv", {1, 10});
        expect_field(f, 0, std::to_string(t.tf), "adaptation_tf.csv", "tf");
        expect_field(f, 1, st.observers[t.observer].label, "adaptation_tf.csv", "observer");
        expect_field(f, 2, n(q.speed), "adaptation_tf.csv", "speed");
        expect_field(f, 3, n(q.torque), "adaptation_tf.csv", "torque");
        expect_field(f, 4, n(w[e]), "adaptation_tf.csv", "w");
        expect_field(f, 10, r.cls, "adaptation_tf.csv", "class");
      }
      break;
    }
    case TaskKind::mismatch: {
      const MismatchTask& t = p.mms[k - p.n_tf_end];
      const LinearMismatch& m = st.linear.mismatch[t.mismatch];
      if (r.rows.size() != 1) fail("not one estimation_error.csv row");
      const auto f = checked_fields(r.rows[0], estimation_error_columns().size(), "estimation_error.csv", {1, 2, 6, 12});
      expect_field(f, 0, std::to_string(t.mismatch), "estimation_error.csv", "mismatch");
      expect_field(f, 1, st.observers[t.observer].label, "estimation_error.csv", "observer");
      expect_field(f, 2, m.params[t.param], "estimation_error.csv", "param");
      expect_field(f, 3, n(t.ratio), "estimation_error.csv", "ratio");
      expect_field(f, 4, n(m.speed), "estimation_error.csv", "speed");
      expect_field(f, 5, n(m.torque), "estimation_error.csv", "torque");
      expect_field(f, 6, r.cls, "estimation_error.csv", "class");
      if (f[7] != "0" && f[7] != "1") fail("estimation_error.csv row with equilibrium '" + f[7] + "'");
      expect_field(f, 12, m.closed_loop ? "closed_loop" : "estimator", "estimation_error.csv", "analysis");
      break;
    }
    case TaskKind::tolerance: {
      const std::size_t o = k / p.n_cells, c = k % p.n_cells;
      const std::vector<int>& errors = st.tolerance.errors;
      if (r.rows.size() != errors.size())
        fail("tolerance.csv rows: " + std::to_string(r.rows.size()) + ", not one per error (" +
             std::to_string(errors.size()) + ")");
      for (std::size_t e = 0; e < r.rows.size(); ++e) {
        const auto f = checked_fields(r.rows[e], tolerance_columns().size(), "tolerance.csv", {2, 4, 5, 7, 11, 15, 19});
        expect_field(f, 0, n(p.cells[c].speed_given), "tolerance.csv", "speed");
        expect_field(f, 1, n(p.cells[c].torque), "tolerance.csv", "torque");
        expect_field(f, 2, st.observers[o].label, "tolerance.csv", "observer");
        expect_field(f, 4, quantity_key(Quantity(errors[e])), "tolerance.csv", "error");
        expect_field(f, 7, r.cls, "tolerance.csv", "nominal_class");
        for (const std::size_t lk : {std::size_t(11), std::size_t(15)}) {
          bool known = f[lk] == "not_linearizable";
          for (const char* name : kLimitKindNames) known = known || f[lk] == name;
          if (!known) fail("tolerance.csv row with limit '" + f[lk] + "'");
        }
      }
      break;
    }
    case TaskKind::curve: {
      const CurveTask& t = p.curves[k - p.n_tol_end];
      if (r.rows.size() != 1) fail("not one tolerance_curve.csv row");
      const auto f = checked_fields(r.rows[0], tolerance_curve_columns().size(), "tolerance_curve.csv", {0, 1, 2, 9, 10});
      expect_field(f, 0, st.observers[t.observer].label, "tolerance_curve.csv", "observer");
      expect_field(f, 1, quantity_key(Quantity(st.tolerance.errors[t.error])), "tolerance_curve.csv", "error");
      expect_field(f, 3, n(t.deviation), "tolerance_curve.csv", "deviation");
      expect_field(f, 9, r.cls == "stable" ? "" : r.cls, "tolerance_curve.csv", "failure");
      break;
    }
    case TaskKind::mc: {
      const std::size_t o = (k - p.n_curve_end) / p.n_cells, c = (k - p.n_curve_end) % p.n_cells;
      const std::vector<int>& errors = st.tolerance.errors;
      const std::size_t want = errors.size() + (st.tolerance.box ? 1 : 0);
      if (r.rows.size() != want)
        fail("tolerance_mc.csv rows: " + std::to_string(r.rows.size()) + ", not one per error and the box's (" +
             std::to_string(want) + ")");
      for (std::size_t e = 0; e < r.rows.size(); ++e) {
        const auto f = checked_fields(r.rows[e], tolerance_mc_columns().size(), "tolerance_mc.csv", {2, 4, 5, 7, 12, 20});
        expect_field(f, 0, n(p.cells[c].speed_given), "tolerance_mc.csv", "speed");
        expect_field(f, 1, n(p.cells[c].torque), "tolerance_mc.csv", "torque");
        expect_field(f, 2, st.observers[o].label, "tolerance_mc.csv", "observer");
        expect_field(f, 4, e < errors.size() ? quantity_key(Quantity(errors[e])) : "box", "tolerance_mc.csv", "error");
        for (const std::size_t lk : {std::size_t(12), std::size_t(20)}) {
          bool known = f[lk].empty() && e == errors.size() && lk == 12;  // the box has no lower side
          for (McLimitKind m : {McLimitKind::reach, McLimitKind::unstable, McLimitKind::nominal, McLimitKind::infeasible})
            known = known || f[lk] == mc_limit_name(m);
          if (!known) fail("tolerance_mc.csv row with limit '" + f[lk] + "'");
        }
      }
      break;
    }
    case TaskKind::sobol: {
      const std::size_t o = (k - p.n_mc_end) / p.n_cells, c = (k - p.n_mc_end) % p.n_cells;
      const std::vector<Quantity> inputs = sobol_inputs(st);
      if (r.rows.size() != 2 * inputs.size())
        fail("sensitivity.csv rows: " + std::to_string(r.rows.size()) + ", not two per uncertain quantity (" +
             std::to_string(2 * inputs.size()) + ")");
      for (std::size_t e = 0; e < r.rows.size(); ++e) {
        const auto f = checked_fields(r.rows[e], sensitivity_columns().size(), "sensitivity.csv", {2, 4, 5, 6, 18});
        expect_field(f, 0, n(p.cells[c].speed_given), "sensitivity.csv", "speed");
        expect_field(f, 1, n(p.cells[c].torque), "sensitivity.csv", "torque");
        expect_field(f, 2, st.observers[o].label, "sensitivity.csv", "observer");
        expect_field(f, 4, e < inputs.size() ? "failure" : "growth", "sensitivity.csv", "output");
        expect_field(f, 5, quantity_key(inputs[e % inputs.size()]), "sensitivity.csv", "error");
        expect_field(f, 7, std::to_string(st.tolerance.sobol_samples), "sensitivity.csv", "samples");
        if (f[16] != "0" && f[16] != "1") fail("sensitivity.csv row with significant '" + f[16] + "'");
      }
      break;
    }
    case TaskKind::headline:
      break;
  }
  out = std::move(r);
  return k;
}

const char* command_of(const LinearPlan& p) { return p.tolerance ? "tolerance" : "linearize"; }
const char* records_file_of(const LinearPlan& p) { return p.tolerance ? kToleranceRecordsFile : kLinearRecordsFile; }
// The default output directory, beside a run's results of the same study.
fs::path default_dir_of(const Study& st, const LinearPlan& p) {
  return fs::path("out") / st.name / (p.tolerance ? "tolerance" : "linear");
}

RecordKey linear_key(const LinearPlan& p, const std::string& id) { return {command_of(p), id, p.n_tasks, "tasks"}; }

// Adds linearize's records file to `set` (every record checked); throws
// DamagedRecords naming the file and line of a damaged line before the
// last, std::runtime_error for another study's, build's or command's.
RecordHeader add_linear_records(LinearRecordSet& set, const fs::path& file, const Study& st, const LinearPlan& p,
                                const std::string& id, std::uint64_t* keep = nullptr) {
  if (set.recs.empty()) set.recs.resize(p.n_tasks);
  return scan_record_lines(
      file, linear_key(p, id),
      [&](const std::string& line, std::uint64_t, const Shard& shard) {
        LinearRecord r;
        const std::size_t k = check_linear_record(line, st, p, id, r);
        if (!shard.owns(k)) fail("task " + std::to_string(k) + " is not in shard " + shard.text());
        if (set.recs[k].has) return false;
        set.recs[k] = std::move(r);
        ++set.count;
        return true;
      },
      [&](long number, const std::string& why) {
        throw DamagedRecords(file.string() + ":" + std::to_string(number) + ": damaged record (" + why + ")");
      },
      keep);
}

RecordedCommand linear_records(const Study& st, const LinearPlan& p, const std::string& id) {
  RecordedCommand c;
  c.command = command_of(p);
  c.records_file = records_file_of(p);
  c.files = p.tolerance ? std::vector<std::string>{"tolerance.csv", "tolerance_curve.csv", "tolerance_mc.csv", "sensitivity.csv"} : linearize_files();
  c.key = linear_key(p, id);
  c.read = [&st, &p, id](const fs::path& file, std::uint64_t* keep) {
    LinearRecordSet set;
    add_linear_records(set, file, st, p, id, keep);
    std::vector<char> has;
    for (const LinearRecord& r : set.recs) has.push_back(r.has);
    return has;
  };
  c.drop_damaged = [&st, &p, id](const fs::path& file) {
    std::vector<char> seen(p.n_tasks, 0);
    return drop_damaged_lines(file, linear_key(p, id), [&](const std::string& line, std::uint64_t, const Shard& shard) {
      LinearRecord r;
      const std::size_t k = check_linear_record(line, st, p, id, r);
      if (!shard.owns(k)) fail("task " + std::to_string(k) + " is not in shard " + shard.text());
      if (seen[k]) return false;
      seen[k] = 1;
      return true;
    });
  };
  return c;
}

// What the tasks need, built once.
struct LinearSetup {
  LinearOptions opt;
  std::vector<InstanceSpec> specs;
  std::vector<DriveConfig> cfgs;
  std::vector<SampleDraw> draws;  // with linear.monte_carlo or tolerance.monte_carlo
  SobolDesign sobol;              // with tolerance.sobol_samples
  std::vector<double> scan;       // the headline's speeds
  std::vector<ModelError> box;    // the headline's model errors
};

LinearSetup setup_of(const Study& st) {
  LinearSetup s;
  s.opt = options_of(st);
  for (const ObserverChoice& o : st.observers) {
    s.specs.push_back(nominal_instance(st, o));
    s.cfgs.push_back(block_config(st, o));
  }
  if (st.linear.monte_carlo || st.tolerance.monte_carlo) s.draws = draw_samples(st);
  if (st.tolerance.sobol_samples > 0) s.sobol = sobol_design(st);
  const LinearHeadlineSpec& hl = st.linear.headline;
  s.box = tolerance_box(hl.Rs, hl.Rr, hl.Lm, hl.Lsigma);
  const long n_scan = std::lround((hl.speed_from - hl.speed_to) / hl.speed_step);
  for (long k = 0; k <= n_scan; ++k) s.scan.push_back(hl.speed_from - hl.speed_step * double(k));
  return s;
}

// Computes task k; its record line, or nothing when `stop` came first.
// `mc_ns` accumulates the time of the Monte Carlo samples.
std::optional<std::string> compute_task(const Study& st, const LinearPlan& p, const LinearSetup& su,
                                        const std::string& id, std::size_t k, const std::atomic<bool>* stop,
                                        std::atomic<long long>& mc_ns) {
  const auto stopped = [&] { return stop && stop->load(std::memory_order_relaxed); };
  nlohmann::json j;
  j["task"] = k;
  j["study"] = id;
  LinearResult res;
  std::vector<std::string> rows;
  const LinearOptions& opt = su.opt;
  switch (p.kind(k)) {
    case TaskKind::map: {
      const std::size_t o = k / p.n_cells, c = k % p.n_cells;
      const Cell& cell = p.cells[c];
      const OperatingPoint op{cell.omega, cell.torque};
      res = linearize(su.specs[o], su.cfgs[o], op, opt);
      std::optional<McCell> mc;
      if (st.linear.monte_carlo) {
        // Parameter Monte Carlo over the study's samples: the counts are
        // order-free, so the row is the same for any thread count.
        const auto t1 = std::chrono::steady_clock::now();
        // With the model perturbed the plant is the same for every sample, so
        // is the exact model's equilibrium each sample continues from.
        ExactStart start;
        if (st.perturb_model) start = exact_start(su.specs[o], su.cfgs[o], op, opt);
        McCell m;
        for (std::size_t d = 0; d < su.draws.size(); ++d) {
          if (stopped()) return std::nullopt;
          InstanceSpec s = make_instance(st, cell, c, su.draws[d], d, st.observers[o]);
          // The linearization's scope: the model's errors only (validation
          // refuses uncertain inverter and sensor quantities).
          s.p.inverter = su.specs[o].p.inverter;
          s.p.sensors = su.specs[o].p.sensors;
          const LinearResult r = linearize(s, su.cfgs[o], op, opt, st.perturb_model ? &start : nullptr);
          ++m.samples;
          m.unstable += r.cls == LinearClass::unstable;
          m.not_stable += r.cls != LinearClass::stable;
          m.no_equilibrium += r.cls == LinearClass::no_equilibrium;
          if (r.n_eig > 0 && std::isfinite(r.max_real)) m.max_real = std::max(m.max_real, r.max_real);
        }
        mc = m;
        mc_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t1).count();
      }
      rows.push_back(map_row(st, cell, o, res, mc ? &*mc : nullptr));
      break;
    }
    case TaskKind::sweep: {
      const SweepTask& t = p.sweeps[k - p.n_map];
      const LinearSweep& sw = st.linear.sweeps[t.sweep];
      InstanceSpec s = su.specs[t.observer];
      OperatingPoint op{sw.speed, sw.torque};
      for (const std::string& q : sw.params) apply_sweep_param(s, op, sweep_param_of(q), t.value);
      res = linearize(s, su.cfgs[t.observer], op, opt);
      rows = spectra_rows(st, t, res, op);
      break;
    }
    case TaskKind::tf: {
      const TfTask& t = p.tfs[k - p.n_sw_end];
      const std::size_t o = t.observer;
      const LinearTfPoint& q = st.linear.tf[t.tf];
      const OperatingPoint op{q.speed, q.torque};
      res = linearize(su.specs[o], su.cfgs[o], op, opt);
      std::vector<std::complex<double>> g;
      if (res.equilibrium)
        g = adaptation_response(su.specs[o], su.cfgs[o], op, res, log_spaced(q.w_min, q.w_max, q.steps), opt.analysis);
      rows = tf_rows(st, t, res, g);
      break;
    }
    case TaskKind::mismatch: {
      // The model's parameter off by the ratio, the plant nominal: the
      // equilibrium's speed error, or no equilibrium at all.
      const MismatchTask& t = p.mms[k - p.n_tf_end];
      const std::size_t o = t.observer;
      const LinearMismatch& m = st.linear.mismatch[t.mismatch];
      InstanceSpec s = su.specs[o];
      ModelError e;
      const std::string& q = m.params[t.param];
      (q == "Rs_ratio" ? e.Rs : q == "Rr_ratio" ? e.Rr : q == "Lm_ratio" ? e.Lm : e.Lsigma) = t.ratio;
      apply_model_error(s, e);
      LinearOptions mo = opt;
      mo.analysis = m.closed_loop ? Analysis::closed_loop : Analysis::estimator;
      res = linearize(s, su.cfgs[o], {m.speed, m.torque}, mo);
      rows.push_back(mismatch_row(st, t, res));
      break;
    }
    case TaskKind::tolerance: {
      // Every error alone, each way, from the nominal equilibrium (engine/tolerance.h).
      const std::size_t o = k / p.n_cells, c = k % p.n_cells;
      const CellTolerance t = linear_tolerance(st, p.cells[c], c, st.observers[o], su.cfgs[o], p.errors);
      res = t.nominal;
      rows = tolerance_rows(st, p.cells[c], st.observers[o], p.errors, t);
      break;
    }
    case TaskKind::mc: {
      // Every error alone by simulation, and the whole box (engine/mc_tolerance.h).
      const std::size_t o = (k - p.n_curve_end) / p.n_cells, c = (k - p.n_curve_end) % p.n_cells;
      const std::optional<McCellTolerance> t = mc_tolerance(st, p.cells[c], c, st.observers[o], p.errors, su.draws, stop);
      if (!t) return std::nullopt;
      j["rows"] = tolerance_mc_rows(st, p.cells[c], st.observers[o], p.errors, *t);
      return sealed_line(j.dump());
    }
    case TaskKind::sobol: {
      // Which error drives the failures (engine/sensitivity.h).
      const std::size_t o = (k - p.n_mc_end) / p.n_cells, c = (k - p.n_mc_end) % p.n_cells;
      const std::optional<CellSensitivity> t = cell_sensitivity(st, p.cells[c], c, o, su.sobol, stop);
      if (!t) return std::nullopt;
      j["rows"] = sensitivity_rows(p.cells[c], st.observers[o], su.sobol, *t);
      return sealed_line(j.dump());
    }
    case TaskKind::curve: {
      // The smallest stable |omega_s| at the headline's torque with one error off.
      const CurveTask& t = p.curves[k - p.n_tol_end];
      const ToleranceError& err = p.errors[t.error];
      const Headline c = min_stable_omega_s(st, st.observers[t.observer], su.cfgs[t.observer], err.q, t.deviation,
                                              st.linear.headline.torque, su.scan);
      j["class"] = linear_class_name(c.failure);
      j["rows"] = {tolerance_curve_row(st, st.observers[t.observer], err, t.deviation, c)};
      return sealed_line(j.dump());
    }
    case TaskKind::headline: {
      // The headline number per observer (kernels/linear.h, [linear.headline]).
      const std::size_t o = k - p.n_mm_end;
      const Headline h = headline_min_omega_s(su.specs[o], su.cfgs[o], st.linear.headline.torque, su.scan, su.box, opt);
      j["headline"] = {{"found", h.found},
                       {"speed", exact_text(h.speed)},
                       {"omega_s", exact_text(h.omega_s)},
                       {"first_failure", exact_text(h.first_failure)},
                       {"cells", h.cells}};
      return sealed_line(j.dump());
    }
  }
  j["class"] = linear_class_name(res.cls);
  j["rows"] = rows;
  return sealed_line(j.dump());
}

// The rows of tasks [from, to) that have a record, under the header.
std::string concat_rows(const LinearRecordSet& set, std::size_t from, std::size_t to,
                        const std::vector<std::string>& cols) {
  std::string s = csv_header(cols);
  for (std::size_t k = from; k < to; ++k)
    if (set.recs[k].has)
      for (const std::string& r : set.recs[k].rows) s += r;
  return s;
}

// imrobust tolerance's files: tolerance.csv and the manifest (written last).
nlohmann::json write_tolerance_results(const fs::path& dir, const Study& st, const LinearPlan& p,
                                       const LinearRecordSet& set, const nlohmann::json& run) {
  write_atomically(dir / "tolerance.csv", concat_rows(set, 0, p.n_tol_end, tolerance_columns()));
  nlohmann::json files = {"tolerance.csv"};
  if (!p.curves.empty()) {
    write_atomically(dir / "tolerance_curve.csv", concat_rows(set, p.n_tol_end, p.n_curve_end, tolerance_curve_columns()));
    files.push_back("tolerance_curve.csv");
  }
  if (st.tolerance.monte_carlo) {
    write_atomically(dir / "tolerance_mc.csv", concat_rows(set, p.n_curve_end, p.n_mc_end, tolerance_mc_columns()));
    files.push_back("tolerance_mc.csv");
  }
  if (st.tolerance.sobol_samples > 0) {
    write_atomically(dir / "sensitivity.csv", concat_rows(set, p.n_mc_end, p.n_tasks, sensitivity_columns()));
    files.push_back("sensitivity.csv");
  }
  files.push_back("manifest.json");
  nlohmann::json j = manifest_head(st, "tolerance");
  nlohmann::json errs = nlohmann::json::array();
  for (const ToleranceError& e : p.errors)
    errs.push_back({{"error", quantity_key(e.q)},
                    {"unit", deviation_unit(e.q)},
                    {"half_width", e.half_width},
                    {"lower_end", e.lower_end},
                    {"upper_end", e.upper_end},
                    {"linearizable", e.linearizable}});
  j["tolerance"] = {
      {"what", "per cell and observer, each error alone (the others nominal): the farthest deviation from nominal "
               "each way (lower < 0 < upper) at which the linearized drive is stable, and what ends it (unstable: "
               "max Re(s) crosses 0; no_equilibrium: the equilibrium's branch is lost; discontinuity: a sign "
               "rule's surface; reach: stable to the end searched; nominal: not stable without error); beyond: "
               "the nearest deviation found not stable; slope: d max Re(s) / d deviation at nominal"},
      {"analysis", st.tolerance.closed_loop ? "closed_loop" : "estimator"},
      {"linearization_obstacle", linearization_obstacle(st)},
      {"reach", st.tolerance.reach},
      {"steps", st.tolerance.steps},
      {"accuracy", st.tolerance.accuracy},
      {"errors", errs}};
  if (!p.curves.empty()) {
    const LinearHeadlineSpec& hl = st.linear.headline;
    j["tolerance"]["curve"] = {
        {"what", "per observer and linearizable error, at each deviation alone: the smallest |omega_s| (rad per "
                 "p.u. time) at which T = " + number_text(hl.torque) + " p.u. is held linearly stable, speeds "
                 "scanned from " + number_text(hl.speed_from) + " down to " + number_text(hl.speed_to) +
                 " p.u., step " + number_text(hl.speed_step) + " ([linear.headline]); 'speed' is the lowest "
                 "stable speed, 'first_failure' the one below it and 'failure' its class"},
        {"torque", hl.torque},
        {"steps", st.tolerance.curve_steps}};
    j["tolerance_curve_columns"] = tolerance_curve_columns();
  }
  if (st.tolerance.monte_carlo) {
    j["tolerance"]["monte_carlo"] = {
        {"what", "per cell and observer, each error alone by simulation (imrobust run's drives and outcomes): the "
                 "farthest deviation each way at which at most 'level' of the drives are unstable (diverged or "
                 "oscillating), p_unstable there with its exact 95 % interval, what ends it (unstable; reach; "
                 "nominal: more than 'level' unstable without error; infeasible: the sensored reference does not "
                 "reach the cell), the nearest deviation found beyond and its p_unstable; the others nominal or "
                 "drawn ('others'); row 'box': the largest scale of every [uncertainty] deviation at once"},
        {"level", st.tolerance.level},
        {"others", st.tolerance.others_sampled ? "sampled" : "nominal"},
        {"samples", mc_tolerance_samples(st)},
        {"box_samples", st.samples}};
    j["tolerance_mc_columns"] = tolerance_mc_columns();
  }
  if (st.tolerance.sobol_samples > 0) {
    nlohmann::json inputs = nlohmann::json::array();
    for (Quantity q : sobol_inputs(st)) inputs.push_back(quantity_key(q));
    j["tolerance"]["sensitivity"] = {
        {"what", "per cell and observer, Sobol indices of every uncertain quantity over [uncertainty]: first order "
                 "(Saltelli 2010) and total (Jansen 1999) of the failure indicator (run's unstable) and of the "
                 "closed-loop growth rate max Re(s), pick-freeze over run's samples 0..2N-1 (A, B) and A with each "
                 "quantity from B; 95 % percentile-bootstrap intervals over the N rows; significant: the total "
                 "index's interval above 0; absent: why an output has no indices"},
        {"samples", st.tolerance.sobol_samples},
        {"drives", st.tolerance.sobol_samples * (inputs.size() + 2)},
        {"bootstrap", st.tolerance.bootstrap},
        {"inputs", inputs}};
    // The cells drawn as tornado charts: tolerance.tornado's, or a small grid's every cell.
    nlohmann::json tornado = nlohmann::json::array();
    if (!st.tolerance.tornado.empty())
      tornado.push_back({st.tolerance.tornado[0], st.tolerance.tornado[1]});
    else if (p.n_cells <= 4)
      for (const Cell& c : p.cells) tornado.push_back({c.speed_given, c.torque});
    j["tolerance"]["sensitivity"]["tornado"] = tornado;
    j["sensitivity_columns"] = sensitivity_columns();
  }
  j["counts"] = {{"cells", p.n_cells}, {"observers", p.n_obs}, {"errors", st.tolerance.errors.size()},
                 {"curve_points", p.curves.size()}};
  j["build"] = build_info(st);
  j["files"] = files;
  j["tolerance_columns"] = tolerance_columns();
  j["complete"] = set.count == p.n_tasks;
  j["run"] = run;
  write_atomically(dir / "manifest.json", j.dump(2) + "\n");
  return j;
}

// The final files from the records, in task order (tasks without a record
// are left out, and the manifest says complete = false); returns the
// manifest, written last.
nlohmann::json write_linear_results(const fs::path& dir, const Study& st, const LinearPlan& p,
                                    const LinearRecordSet& set, const nlohmann::json& run, double mc_wall) {
  if (p.tolerance) return write_tolerance_results(dir, st, p, set, run);
  const auto concat = [&](std::size_t from, std::size_t to, const std::vector<std::string>& cols) {
    return concat_rows(set, from, to, cols);
  };
  std::vector<std::string> map_cols = linear_map_columns();
  if (st.linear.monte_carlo) map_cols.insert(map_cols.end(), linear_mc_columns().begin(), linear_mc_columns().end());
  std::vector<std::string> files = {"linear_map.csv"};
  write_atomically(dir / "linear_map.csv", concat(0, p.n_map, map_cols));
  if (!p.sweeps.empty()) {
    write_atomically(dir / "spectra.csv", concat(p.n_map, p.n_sw_end, spectra_columns()));
    files.push_back("spectra.csv");
  }
  if (!p.tfs.empty()) {
    write_atomically(dir / "adaptation_tf.csv", concat(p.n_sw_end, p.n_tf_end, adaptation_tf_columns()));
    files.push_back("adaptation_tf.csv");
  }
  if (!p.mms.empty()) {
    write_atomically(dir / "estimation_error.csv", concat(p.n_tf_end, p.n_mm_end, estimation_error_columns()));
    files.push_back("estimation_error.csv");
  }
  const std::size_t n_obs = p.n_obs, n_cells = p.n_cells, n_map = p.n_map;

  // Class counts per observer (the summary a reader wants first).
  nlohmann::json counts = nlohmann::json::object();
  for (std::size_t o = 0; o < n_obs; ++o) {
    nlohmann::json c = nlohmann::json::object();
    for (int k = 0; k < kLinearClassCount; ++k) c[linear_class_name(LinearClass(k))] = 0;
    for (std::size_t i = 0; i < n_cells; ++i)
      if (const LinearRecord& r = set.recs[o * n_cells + i]; r.has) c[r.cls] = c[r.cls].get<int>() + 1;
    counts[st.observers[o].label] = c;
  }
  const LinearHeadlineSpec& hl = st.linear.headline;
  files.push_back("manifest.json");
  nlohmann::json j = manifest_head(st, "linearize");
  j["linear"] = {{"analysis", st.linear.closed_loop ? "closed_loop" : "estimator"},
                 {"tolerance", st.linear.tolerance > 0 ? nlohmann::json(st.linear.tolerance) : nlohmann::json("accuracy")},
                 {"Ts_pu", st.base_config.Ts},
                 {"classes", counts},
                 {"scope", "nominal drive (model = plant), ideal inverter and sensors in the linearization: dead "
                           "time and current offsets break rotational invariance and have no equilibrium to "
                           "linearize about; only the simulation maps (imrobust run) cover them. [uncertainty] "
                           "and [mc] are used only with linear.monte_carlo (model errors only); otherwise model "
                           "errors enter through the *_ratio sweeps and [[linear.mismatch]]"},
                 {"max_real_units", "1/(p.u. time) = ln(spectral_radius)/Ts"},
                 {"omega_s_units", "rad per p.u. time"}};
  nlohmann::json head = nlohmann::json::object();
  for (std::size_t o = 0; o < n_obs; ++o) {
    const Headline& h = set.recs[p.n_mm_end + o].headline;  // a missing one is Headline{}, as before records
    head[st.observers[o].label] = {{"found", h.found},
                                   {"min_abs_omega_s", h.found ? nlohmann::json(std::fabs(h.omega_s)) : nlohmann::json()},
                                   {"speed", h.speed},
                                   {"first_failure_speed", h.first_failure},
                                   {"cells", h.cells}};
  }
  j["linear"]["headline"] = {
      {"what", "smallest |omega_s| (rad per p.u. time) at which T = " + number_text(hl.torque) +
                   " p.u. is held linearly stable for every model error of the set; speeds scanned from " +
                   number_text(hl.speed_from) + " down to " + number_text(hl.speed_to) + " p.u., step " +
                   number_text(hl.speed_step) +
                   "; 'speed' is the lowest stable speed, 'first_failure_speed' the one below where some error "
                   "is not stable"},
      {"torque", hl.torque},
      {"tolerance_set", tolerance_set_text(hl)},
      {"observers", head}};
  if (st.linear.monte_carlo) {
    const double evals = double(n_map) * double(st.samples);
    j["linear"]["monte_carlo"] = {
        {"samples", st.samples},
        {"what", "per cell, the fractions of the study's samples ([uncertainty], [mc]; the same paired draws as "
                 "imrobust run) whose linearization is unstable (mc_unstable), not stable (mc_not_stable: "
                 "unstable, marginal, no equilibrium or on a discontinuity) or without equilibrium"},
        {"wall_time_s", mc_wall},
        {"sample_cells_per_s", mc_wall > 0 ? evals / mc_wall : 0.0}};
  }
  j["counts"] = {{"cells", n_cells},         {"observers", n_obs},          {"map_cells", n_map},
                 {"sweep_points", p.sweeps.size()}, {"tf_points", p.tfs.size()}, {"mismatch_points", p.mms.size()}};
  j["build"] = build_info(st);
  j["files"] = files;
  j["linear_map_columns"] = linear_map_columns();
  if (!p.sweeps.empty()) j["spectra_columns"] = spectra_columns();
  if (!p.tfs.empty()) j["adaptation_tf_columns"] = adaptation_tf_columns();
  if (!p.mms.empty()) j["estimation_error_columns"] = estimation_error_columns();
  j["complete"] = set.count == p.n_tasks;
  j["run"] = run;
  write_atomically(dir / "manifest.json", j.dump(2) + "\n");
  return j;
}

void report_headlines(const Study& st, const LinearPlan& p, const LinearRecordSet& set) {
  const LinearHeadlineSpec& hl = st.linear.headline;
  for (std::size_t o = 0; o < p.n_obs; ++o) {
    const Headline& h = set.recs[p.n_mm_end + o].headline;
    std::cerr << "imrobust: " << st.observers[o].label << ": headline min |omega_s| at T = " << number_text(hl.torque)
              << " over the tolerance set: "
              << (h.found ? number_text(std::fabs(h.omega_s)) : "none (unstable at " + number_text(hl.speed_from) + ")")
              << " (speed " << h.speed << ")\n";
  }
}

}  // namespace

int linearize_command(const LinearizeArgs& a, const std::atomic<bool>* stop) {
  StudySource src;
  std::optional<Study> loaded = load_or_report(a.study, a.sets, &src);
  if (!loaded) return kExitBadInput;
  const Study st = std::move(*loaded);
  const std::optional<Shard> parsed = a.shard.empty() ? Shard{} : parse_shard(a.shard);
  if (!parsed) {
    std::cerr << "imrobust: --shard " << a.shard << ": expected K/N with 1 <= K <= N <= " << kMaxShards << "\n";
    return kExitBadInput;
  }
  const Shard shard = *parsed;
  try {
    const LinearPlan p = plan_tasks(st, a.tolerance);
    const fs::path dir = default_dir(a.out, default_dir_of(st, p));
    if (a.tolerance && st.tolerance.errors.empty()) {
      std::cerr << "imrobust: " << a.study << ": [tolerance] searches the errors of [uncertainty], and this study has "
                   "none: give [uncertainty] a distribution for each error to search (its half-width sets the scale)\n";
      return kExitBadInput;
    }
    if (a.tolerance && !a.quiet) {
      if (const std::string why = linearization_obstacle(st); !why.empty())
        std::cerr << "imrobust: note: the nominal drive of " << a.study << " has " << why
                  << ", which break rotational invariance: it has no equilibrium to linearize about, and its "
                     "linear tolerance rows say so (nominal_class no_equilibrium or marginal)\n";
    }
    const std::string id = study_id(st);
    const RecordedCommand recorded = linear_records(st, p, id);
    DirState state;
    try {
      lock_output_dir(dir);  // creates nothing where prepare_out_dir refuses
      state = prepare_out_dir(dir, recorded, st.resolved, shard, a.resume, a.force, a.drop_damaged, a.quiet);
    } catch (const std::exception& e) {
      std::cerr << "imrobust: " << e.what() << "\n";
      return kExitBadInput;
    }
    const fs::path records = dir / records_file_of(p);
    std::vector<std::size_t> todo;
    for (std::size_t k = 0; k < p.n_tasks; ++k)
      if (shard.owns(k) && !(state.records && state.has[k])) todo.push_back(k);
    if (state.records && !a.quiet)
      std::cerr << "imrobust: resuming: " << state.recorded() << " tasks are in " << records.string() << "\n";

    const LinearSetup su = setup_of(st);
    std::atomic<std::size_t> finished{0};
    std::atomic<long long> mc_ns{0};
    const int threads = a.threads > 0 ? a.threads : tbb::info::default_concurrency();
    const auto t0 = std::chrono::steady_clock::now();
    {
      RecordWriter writer(records, task_header_line(st, src, shard, command_of(p), p.n_tasks),
                          state.records ? state.keep : 0);
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, todo.size(), 16), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          if (stop && stop->load(std::memory_order_relaxed)) return;
          if (const std::optional<std::string> line = compute_task(st, p, su, id, todo[i], stop, mc_ns)) {
            writer.append(*line);
            finished.fetch_add(1, std::memory_order_relaxed);
          }
        }
      });
      writer.sync();
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double mc_wall = double(mc_ns.load()) * 1e-9 / threads;  // the Monte Carlo's share of the wall time

    LinearRecordSet set;
    add_linear_records(set, records, st, p, id);
    const std::size_t owned = shard.owned(p.n_tasks);
    const bool interrupted = stop && stop->load() && set.count < owned;
    const nlohmann::json run = {{"threads", threads},
                                {"wall_time_s", wall},
                                {"cells_per_s", wall > 0 ? double(finished.load()) / wall : 0.0},
                                {"tasks_computed", finished.load()}};
    if (interrupted) {
      std::cerr << "imrobust: interrupted: " << set.count << " of " << owned << " tasks are kept in "
                << records.string() << "; to finish them run\n  " << resume_command(a.argv, "") << "\n";
      if (shard.n == 1) write_linear_results(dir, st, p, set, run, mc_wall);
      return kExitInterrupted;
    }
    if (shard.n > 1) {
      if (!a.quiet)
        std::cerr << "imrobust: shard " << shard.text() << " complete (" << owned << " tasks) in " << records.string()
                  << "; with every shard done, imrobust merge DIR_1 ... DIR_" << shard.n << " --out DIR\n";
      return kExitOk;
    }
    nlohmann::json j = write_linear_results(dir, st, p, set, run, mc_wall);
    if (a.render && st.render && !draw_into_manifest(dir, j, [&] { return render_linear_directory(dir, a.quiet); }))
      return kExitFailure;
    if (!a.quiet && !p.tolerance) report_headlines(st, p, set);
    if (!a.quiet && st.linear.monte_carlo && finished.load() > 0)
      std::cerr << "imrobust: Monte Carlo: " << st.samples << " samples x " << p.n_map << " cells in " << mc_wall
                << " s (" << (mc_wall > 0 ? double(p.n_map) * st.samples / mc_wall : 0.0) << " sample-cells/s)\n";
    const fs::path main_file = dir / (p.tolerance ? "tolerance.csv" : "linear_map.csv");
    if (!a.quiet && finished.load() == 0)
      std::cerr << "imrobust: wrote " << main_file.string() << " from " << records.string()
                << " (nothing left to compute)\n";
    else if (!a.quiet && p.tolerance)
      std::cerr << "imrobust: wrote " << main_file.string() << " (" << p.n_cells << " cells x " << p.n_obs
                << " observers x " << st.tolerance.errors.size() << " errors, " << p.curves.size()
                << " points of the |omega_s| curve, " << finished.load()
                << " tasks computed, " << wall << " s, " << threads << " threads)\n";
    else if (!a.quiet)
      std::cerr << "imrobust: wrote " << main_file.string() << " (" << p.n_map << " cells, "
                << p.sweeps.size() << " sweep points, " << finished.load() << " tasks computed, " << wall << " s, "
                << threads << " threads)\n";
    return kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "imrobust: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

int merge_linearize(const MergeArgs& a, const std::vector<RecordHeader>& headers, const std::atomic<bool>* stop) {
  const RecordHeader& h0 = headers.front();
  // The study as the shards recorded it (its file may have changed since).
  std::optional<Study> loaded = load_or_report(h0.source);
  if (!loaded) return kExitBadInput;
  const Study st = std::move(*loaded);
  const std::string id = study_id(st);
  if (id != h0.id)
    throw Refusal("the shards were computed by another build of imrobust (study id " + h0.id + ", this build gives " +
                  id + ")");
  const LinearPlan p = plan_tasks(st, h0.command == "tolerance");
  LinearRecordSet set;
  for (std::size_t i = 0; i < headers.size(); ++i) {
    const std::size_t before = set.count;
    try {
      add_linear_records(set, fs::path(a.dirs[i]) / records_file_of(p), st, p, id);
    } catch (const DamagedRecords& e) {
      std::string cmd = std::string("imrobust ") + command_of(p) + " " + shell_quote(h0.source.path);
      for (const std::string& kv : h0.source.sets) cmd += " --set " + shell_quote(kv);
      throw Refusal(std::string(e.what()) + "; to compute its damaged tasks again run\n  " + cmd + " --shard " +
                    headers[i].shard.text() + " --out " + shell_quote(a.dirs[i]) + " --resume --drop-damaged");
    } catch (const std::exception& e) {
      throw Refusal(e.what());
    }
    const std::size_t owned = headers[i].shard.owned(p.n_tasks);
    if (set.count - before != owned)
      throw Refusal(a.dirs[i] + ": shard " + headers[i].shard.text() + " is unfinished (" +
                    std::to_string(set.count - before) + " of " + std::to_string(owned) +
                    " tasks); finish it with imrobust " + command_of(p) + " ... --shard " + headers[i].shard.text() + " --resume");
  }
  const fs::path dir = claim_merge_dir(a, default_dir_of(st, p), linear_records(st, p, id), st.resolved);
  if (stop && stop->load()) throw Interrupted("interrupted before " + (dir / "manifest.json").string() + " was written");
  const auto t0 = std::chrono::steady_clock::now();
  const nlohmann::json run = {{"merged_shards", h0.shard.n}, {"wall_time_s", 0.0}};
  nlohmann::json manifest = write_linear_results(dir, st, p, set, run, 0.0);
  manifest["run"]["wall_time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_atomically(dir / "manifest.json", manifest.dump(2) + "\n");
  if (a.render && st.render &&
      !draw_into_manifest(dir, manifest, [&] { return render_linear_directory(dir, a.quiet); }))
    return kExitFailure;
  if (!a.quiet) std::cerr << "imrobust: merged " << a.dirs.size() << " shards into " << dir.string() << "\n";
  return kExitOk;
}

}  // namespace imr::engine
