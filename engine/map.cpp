#include "engine/map.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numeric>

#include "engine/draws.h"
#include "engine/paired.h"
#include "engine/sequential.h"

namespace imr::engine {

std::string number_text(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  if (x == 0) return "0";  // no "-0"
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

void wilson95(int k, int n, double& lo, double& hi) {
  if (n <= 0) {
    lo = 0, hi = 1;
    return;
  }
  const double z = 1.959963984540054, p = double(k) / n, z2n = z * z / n;
  const double centre = (p + z2n / 2) / (1 + z2n);
  const double half = z / (1 + z2n) * std::sqrt(p * (1 - p) / n + z2n / (4.0 * n));
  lo = std::max(0.0, centre - half);
  hi = std::min(1.0, centre + half);
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double mean(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}
double percentile(std::vector<double> v, double q) {  // nearest rank
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t rank = std::size_t(std::ceil(q * double(v.size())));
  return v[std::min(v.size() - 1, rank > 0 ? rank - 1 : 0)];
}

double final_value(const std::vector<ProfilePoint>& shape) { return shape.empty() ? 1.0 : shape.back().v; }

// Plant rotor resistance of a sample, for the synchronous frequency.
double plant_Rr(const Study& st, const SampleDraw& d) {
  if (st.perturb_model) return st.machine.Rr;
  return st.machine.Rr * d.q[int(Quantity::Rr)] * (1 + st.copper_alpha * d.q[int(Quantity::temperature)]);
}

}  // namespace

bool feasible(const Study& st, const Cell& cell, const InstanceResult& r) {
  if (!r.done) return false;
  if (std::isfinite(r.m.decided_at) && r.m.outcome == Outcome::diverged && r.m.decided_at < double(st.steps) * st.base_config.Ts)
    return false;  // the plant itself went non-finite
  if (r.m.limit_fraction > st.thresholds.limit_fraction) return false;
  if (st.mode == ControlMode::dynamometer)
    return std::fabs(r.te - cell.torque * final_value(st.torque_shape)) <= st.feasible_torque;
  return std::fabs(r.speed_true - cell.omega * final_value(st.speed_shape)) <= st.feasible_speed;
}

bool is_unstable_outcome(const std::string& name) {
  for (int k = 0; k < kOutcomeCount; ++k)
    if (name == outcome_name(Outcome(k))) return is_unstable(Outcome(k));
  return false;
}

int samples_used(const Study& st, const CellResults& r, std::size_t o) {
  if (!r.used.empty()) return r.used[o];
  if (!st.adaptive.sequential) return st.samples;
  std::vector<bool> unstable;
  for (std::size_t s = 0; s < std::size_t(st.samples); ++s)
    unstable.push_back(is_unstable(r.sensorless[o * std::size_t(st.samples) + s].m.outcome));
  return samples_used(unstable, st.adaptive.round, st.adaptive.levels);
}

std::vector<CellSummary> summarize_cell(const Study& st, const Cell& cell, const std::vector<SampleDraw>& samples,
                                        const CellResults& res) {
  std::vector<CellSummary> rows;
  for (std::size_t o = 0; o < st.observers.size(); ++o) {
    const std::size_t n_samples = std::size_t(samples_used(st, res, o)), stride = std::size_t(st.samples);
    CellSummary r;
    r.observer = st.observers[o].label;
    r.speed = cell.speed_given;
    r.torque = cell.torque;
    r.omega = cell.omega;
    r.samples = int(n_samples);
    std::vector<double> err_ss, ripple, signed_err, torque_err, flux_err, flux_mag, growth, speed_true, omega_s;
    int lost = 0;  // diverged or at a limit (is_lost)
    for (std::size_t s = 0; s < n_samples; ++s) {
      const InstanceResult& x = res.sensorless[o * stride + s];
      ++r.outcome_count[int(x.m.outcome)];
      growth.push_back(x.m.growth_rate);
      if (is_unstable(x.m.outcome)) ++r.unstable;
      if (is_lost(x.m.outcome)) ++lost;
      // A diverged lane froze early: its window statistics are truncated.
      if (x.m.outcome != Outcome::diverged) {
        err_ss.push_back(x.m.speed_err_max);
        ripple.push_back(x.m.te_ripple);
        signed_err.push_back(x.m.speed_err_mean);
        torque_err.push_back(x.m.torque_err_mean);
        flux_err.push_back(x.m.flux_angle_err);
        flux_mag.push_back(x.m.flux_mag_err);
      }
      if (!is_unstable(x.m.outcome) && x.psi_sq > 0) {
        speed_true.push_back(x.speed_true);
        omega_s.push_back(stator_frequency(x.speed_true, x.te, plant_Rr(st, samples[s]), x.psi_sq));
      }
    }
    r.p_unstable = double(r.unstable) / double(r.samples);
    r.p_lost = double(lost) / double(r.samples);
    r.p_oscillating = double(r.outcome_count[int(Outcome::oscillating)]) / double(r.samples);
    r.flux_mag_err_mean = mean(flux_mag);
    wilson95(r.unstable, r.samples, r.p_lo, r.p_hi);
    clopper_pearson95(r.unstable, r.samples, r.p_exact_lo, r.p_exact_hi);
    r.err_ss_mean = mean(err_ss);
    r.err_ss_p95 = percentile(err_ss, 0.95);
    r.err_ss_max = err_ss.empty() ? kNaN : *std::max_element(err_ss.begin(), err_ss.end());
    r.te_ripple_mean = mean(ripple);
    r.err_signed_mean = mean(signed_err);
    r.torque_err_mean = mean(torque_err);
    r.flux_angle_err_mean = mean(flux_err);
    r.growth_median = percentile(growth, 0.5);
    r.speed_true = mean(speed_true);
    r.omega_s = mean(omega_s);
    r.feasible = feasible(st, cell, res.sensored);
    r.cell = res.cell;
    rows.push_back(std::move(r));
  }
  return rows;
}

const std::vector<std::string>& map_columns() {
  static const std::vector<std::string> cols = {
      "speed", "torque", "samples", "unstable", "p_unstable", "err_ss_mean", "err_ss_p95", "err_ss_max",
      "te_ripple_mean", "observer", "omega", "p_unstable_lo", "p_unstable_hi", "converged", "biased", "oscillating",
      "limit", "diverged", "err_signed_mean", "torque_err_mean", "flux_angle_err_mean", "growth_median",
      "speed_true", "omega_s", "feasible", "p_lost", "p_oscillating", "flux_mag_err_mean", "p_unstable_exact_lo",
      "p_unstable_exact_hi", "computed", "filled_from"};
  return cols;
}

static std::string header(const std::vector<std::string>& cols) {
  std::string s;
  for (std::size_t k = 0; k < cols.size(); ++k) s += (k ? "," : "") + cols[k];
  return s + "\n";
}

std::string map_header() { return header(map_columns()); }

std::string map_row(const CellSummary& r) {
  const auto n = number_text;
  std::string s = n(r.speed) + "," + n(r.torque) + "," + std::to_string(r.samples) + "," + std::to_string(r.unstable) +
                  "," + n(r.p_unstable) + "," + n(r.err_ss_mean) + "," + n(r.err_ss_p95) + "," + n(r.err_ss_max) + "," +
                  n(r.te_ripple_mean) + "," + r.observer + "," + n(r.omega) + "," + n(r.p_lo) + "," + n(r.p_hi);
  // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on
  // "literal" + std::string&&.
  for (int k = 0; k < kOutcomeCount; ++k) s.append(",").append(std::to_string(r.outcome_count[k]));
  s += ",";
  s += n(r.err_signed_mean) + "," + n(r.torque_err_mean) + "," + n(r.flux_angle_err_mean) + "," +
       n(r.growth_median) + "," + n(r.speed_true) + "," + n(r.omega_s) + "," + (r.feasible ? "1" : "0") + "," +
       n(r.p_lost) + "," + n(r.p_oscillating) + "," + n(r.flux_mag_err_mean) + "," + n(r.p_exact_lo) + "," +
       n(r.p_exact_hi) + ",1," + std::to_string(r.cell) + "\n";
  return s;
}

std::size_t map_column(const char* name) {
  const std::vector<std::string>& c = map_columns();
  return std::size_t(std::find(c.begin(), c.end(), name) - c.begin());
}

std::vector<std::string> map_row_fields(const std::string& row) {
  return split_csv_line(!row.empty() && row.back() == '\n' ? row.substr(0, row.size() - 1) : row);
}

CellVerdict cell_verdict(const std::vector<std::string>& map_rows, const std::vector<double>& levels) {
  static const std::size_t c_p = map_column("p_unstable"), c_lo = map_column("p_unstable_exact_lo"),
                           c_hi = map_column("p_unstable_exact_hi"), c_feasible = map_column("feasible");
  CellVerdict v;
  for (const std::string& row : map_rows) {
    const std::vector<std::string> f = map_row_fields(row);
    const double p = to_number(f.at(c_p)), lo = to_number(f.at(c_lo)), hi = to_number(f.at(c_hi));
    v.cls += f.at(c_feasible);
    for (double level : levels) {
      v.cls += p > level ? 'u' : 's';
      v.undecided = v.undecided || (lo <= level && level <= hi);
    }
    v.cls += '|';
  }
  return v;
}

std::string filled_map_row(const std::string& source_row, const Cell& cell) {
  static const std::size_t c_speed = map_column("speed"), c_torque = map_column("torque"), c_omega = map_column("omega"),
                           c_computed = map_column("computed");
  std::vector<std::string> f = map_row_fields(source_row);
  f.at(c_speed) = number_text(cell.speed_given);
  f.at(c_torque) = number_text(cell.torque);
  f.at(c_omega) = number_text(cell.omega);
  f.at(c_computed) = "0";
  std::string s;
  for (std::size_t k = 0; k < f.size(); ++k) s.append(k ? "," : "").append(f[k]);
  return s + "\n";
}

const std::vector<std::string>& observer_table_columns() {
  static const std::vector<std::string> cols = {
      "observer",       "feasible_cells", "unstable_fraction",   "cells_p_above_half",  "stable_cells",
      "worst_err_ss_max", "pairs",        "unstable_pairs",      "unstable_pair_fraction", "wilson_lo",
      "wilson_hi",      "machine_bootstrap_lo", "machine_bootstrap_hi"};
  return cols;
}

std::string observer_table_csv(const Study& st, const CsvTable& map, const MachineOutcomes& machines) {
  const int c_obs = map.column("observer"), c_feas = map.column("feasible"), c_p = map.column("p_unstable"),
            c_unst = map.column("unstable"), c_err = map.column("err_ss_max");
  std::string s = header(observer_table_columns());
  for (std::size_t k = 0; k < st.observers.size(); ++k) {
    const ObserverChoice& o = st.observers[k];
    int cells = 0, above_half = 0, stable = 0;
    double p_sum = 0, worst = kNaN;
    for (const std::vector<std::string>& r : map.rows) {
      if (r.at(std::size_t(c_obs)) != o.label || r.at(std::size_t(c_feas)) != "1") continue;
      const double p = cell_number(r, c_p), err = cell_number(r, c_err);
      ++cells;
      p_sum += p;
      if (p > 0.5) ++above_half;
      if (r.at(std::size_t(c_unst)) == "0") {
        ++stable;
        if (!(worst >= err)) worst = err;
      }
    }
    s += o.label + "," + std::to_string(cells) + "," + number_text(cells ? p_sum / cells : kNaN) + "," +
         std::to_string(above_half) + "," + std::to_string(stable) + "," + number_text(worst);
    const std::vector<double>& u = machines.unstable.at(k), &n = machines.pairs.at(k);
    const long long unstable = std::llround(std::accumulate(u.begin(), u.end(), 0.0)),
                    pairs = std::llround(std::accumulate(n.begin(), n.end(), 0.0));
    double lo = kNaN, hi = kNaN;
    if (pairs > 0 && pairs <= std::numeric_limits<int>::max()) wilson95(int(unstable), int(pairs), lo, hi);
    const ClusteredFraction f = clustered_fraction(u, n, 2000, stream_key(st.seed, 0x0b5e, k));
    // Field by field: GCC 12 warns (-Wrestrict, a false positive) on "literal" + std::string&&.
    for (const std::string& field : {std::to_string(pairs), std::to_string(unstable), number_text(f.fraction),
                                     number_text(lo), number_text(hi), number_text(f.lo), number_text(f.hi)})
      s.append(",").append(field);
    s += "\n";
  }
  return s;
}

std::string samples_csv(const Study& st, const std::vector<SampleDraw>& samples) {
  std::vector<std::string> cols{"sample"};
  for (int q = 0; q < kQuantityCount; ++q) {
    std::string k = quantity_key(Quantity(q));
    std::replace(k.begin(), k.end(), '.', '_');
    cols.push_back(is_ratio_quantity(Quantity(q)) ? k + "_ratio" : k);
  }
  // What reaches the drive's model: the temperature's factor on Rs and Rr,
  // and each parameter of the model over the plant's, every draw applied
  // (Ls and Lr move with Lm and their leakages).
  for (const char* c : {"temperature_factor", "model_plant_Rs", "model_plant_Rr", "model_plant_Lm", "model_plant_Ls",
                        "model_plant_Lr", "model_plant_J"})
    cols.push_back(c);
  std::string s = header(cols);
  for (std::size_t k = 0; k < samples.size(); ++k) {
    s += std::to_string(k);
    for (int q = 0; q < kQuantityCount; ++q) {
      double v = samples[k].q[q];
      // Reported as model/plant, whichever side was perturbed.
      if (is_ratio_quantity(Quantity(q)) && !st.perturb_model) v = 1 / v;
      s.append(",").append(number_text(v));
    }
    const MachineParams<double> drawn = drawn_machine(st, samples[k]), &nominal = st.machine;
    const MachineParams<double>& model = st.perturb_model ? drawn : nominal;
    const MachineParams<double>& plant = st.perturb_model ? nominal : drawn;
    for (double v : {1 + st.copper_alpha * samples[k].q[int(Quantity::temperature)], model.Rs / plant.Rs,
                     model.Rr / plant.Rr, model.Lm / plant.Lm, model.Ls / plant.Ls, model.Lr / plant.Lr,
                     model.J / plant.J})
      s.append(",").append(number_text(v));
    s += "\n";
  }
  return s;
}

const std::string& instances_header() {
  static const std::string h =
      header({"observer", "cell", "speed", "torque", "sample", "outcome", "decided_at", "speed_err_mean",
              "speed_err_max", "speed_err_pp", "growth_rate", "torque_err_mean", "flux_angle_err", "te_mean",
              "te_ripple", "limit_fraction", "final_error", "speed_true", "flux_mag_err"});
  return h;
}

std::string instance_row(const Study& st, const std::string& label, const Cell& cell, std::size_t cell_index,
                         const std::string& sample, const InstanceResult& x) {
  if (!x.done) return {};
  const auto n = number_text;
  const LaneMetrics& m = x.m;
  // A frozen lane's plant means depend on when its block stopped (a block
  // stops once all its lanes are frozen), so they are not reported.
  const bool frozen = m.outcome == Outcome::diverged && m.decided_at < double(st.steps) * st.base_config.Ts;
  // The sensored run's observer only watches (no adaptation): its errors
  // say nothing of the drive, whose outcome is whether it reached the cell
  // (the feasibility of map.csv).
  const bool watch = label == "sensored";
  const char* outcome = watch ? (feasible(st, cell, x) ? "reached" : "not_reached") : outcome_name(m.outcome);
  std::string row = label + "," + std::to_string(cell_index) + "," + n(cell.speed_given) + "," + n(cell.torque) + "," +
                    sample + "," + outcome + "," + n(m.decided_at / st.omega_base);
  // A lane frozen before its window ends has no window to measure: its
  // metrics are missing (empty), not 0.
  for (double v : {m.speed_err_mean, m.speed_err_max, m.speed_err_pp, m.growth_rate, m.torque_err_mean,
                   m.flux_angle_err, m.te_mean, m.te_ripple, m.limit_fraction, m.final_error, x.speed_true,
                   m.flux_mag_err}) {
    row += ',';
    if (!frozen) row += n(v);
  }
  return row + "\n";
}

bool drive_fails_everywhere(const CsvTable& map) {
  const int c_samples = map.column("samples"), c_diverged = map.column("diverged"), c_limit = map.column("limit"),
            c_feasible = map.column("feasible");
  if (map.rows.empty() || c_samples < 0 || c_diverged < 0 || c_limit < 0 || c_feasible < 0) return false;
  for (const std::vector<std::string>& r : map.rows)
    if (r[std::size_t(c_feasible)] != "0" ||
        cell_number(r, c_diverged) + cell_number(r, c_limit) != cell_number(r, c_samples))
      return false;
  return true;
}

double estimated_run_bytes(const Study& st) {
  const double cells = double(st.grid_speed.size()) * double(st.grid_torque.size());
  const double observers = double(st.observers.size()), samples = double(st.samples);
  // Cells stream through in batches (run_cells), but one whole cell at least
  // is held at once: its results, its record line (an instances.csv row of
  // ~300 characters per instance) and, when instances.csv is assembled, that
  // line parsed again as JSON: about 1 kB per instance of the cell.
  const double one_cell = (samples * observers + 1) * (double(sizeof(InstanceResult)) + 1000);
  // Every cell's map rows (~300 B per observer) stay until map.csv is written.
  const double map_rows = cells * observers * 300;
  // The draws: a uniform and a value per quantity and sample.
  const double draws = samples * (2 * kQuantityCount * 8.0 + double(sizeof(std::vector<double>)));
  return one_cell + map_rows + draws;
}

}  // namespace imr::engine
