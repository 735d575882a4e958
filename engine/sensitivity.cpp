#include "engine/sensitivity.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/draws.h"
#include "engine/map.h"
#include "engine/run.h"
#include "engine/tolerance.h"
#include "kernels/linear.h"
#include "kernels/rng.h"

namespace imr::engine {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

std::vector<Quantity> sobol_inputs(const Study& st) {
  std::vector<Quantity> out;
  for (int q = 0; q < kQuantityCount; ++q)
    if (half_width(st, Quantity(q)) > 0) out.push_back(Quantity(q));
  return out;
}

SobolDesign sobol_design(const Study& st) {
  Study twice = st;
  twice.samples = 2 * st.tolerance.sobol_samples;
  const std::vector<SampleDraw> all = draw_samples(twice);
  const std::size_t n = std::size_t(st.tolerance.sobol_samples);
  SobolDesign d;
  d.a.assign(all.begin(), all.begin() + std::ptrdiff_t(n));
  d.b.assign(all.begin() + std::ptrdiff_t(n), all.end());
  d.inputs = sobol_inputs(st);
  return d;
}

SampleDraw design_point(const SobolDesign& d, std::size_t k) {
  const std::size_t n = d.a.size(), block = k / n, row = k % n;
  if (block == 0) return d.a[row];
  if (block == 1) return d.b[row];
  SampleDraw x = d.a[row];
  const int q = int(d.inputs[block - 2]);
  x.q[q] = d.b[row].q[q];
  return x;
}

std::size_t design_sample(const SobolDesign& d, std::size_t k) {
  const std::size_t n = d.a.size();
  return k / n == 1 ? n + k % n : k % n;
}

namespace {

// The estimates on rows `rows` (a resample of 0..n-1): variance of A and B
// together, first order mean((fB - m) (fABi - fA)) / V, total
// mean((fA - fABi)^2) / 2V. Centring fB on the rows' mean m leaves the
// first order's expectation alone and removes the variance a mean far
// from 0 gives it (a growth rate of -0.007 +- 0.0006).
void estimate(const std::vector<double>& f, std::size_t n, std::size_t d, const std::vector<std::size_t>& rows,
              double& mean, double& variance, std::vector<double>& first, std::vector<double>& total) {
  double s = 0;
  for (std::size_t r : rows) s += f[r] + f[n + r];
  mean = s / double(2 * n);
  double ss = 0;
  for (std::size_t r : rows) ss += (f[r] - mean) * (f[r] - mean) + (f[n + r] - mean) * (f[n + r] - mean);
  variance = ss / double(2 * n - 1);
  first.assign(d, kNaN);
  total.assign(d, kNaN);
  if (!(variance > 0)) return;
  for (std::size_t i = 0; i < d; ++i) {
    const double* e = &f[(2 + i) * n];
    double v1 = 0, vt = 0;
    for (std::size_t r : rows) {
      v1 += (f[n + r] - mean) * (e[r] - f[r]);
      vt += (f[r] - e[r]) * (f[r] - e[r]);
    }
    first[i] = v1 / double(n) / variance;
    total[i] = vt / double(2 * n) / variance;
  }
}

// The 2.5 % and 97.5 % points of v (nearest rank).
void interval95(std::vector<double> v, double& lo, double& hi) {
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    const std::size_t rank = std::size_t(std::ceil(q * double(v.size())));
    return v[std::min(v.size() - 1, rank > 0 ? rank - 1 : 0)];
  };
  lo = at(0.025), hi = at(0.975);
}

}  // namespace

SobolOutput sobol_indices(const std::vector<double>& f, std::size_t n, std::size_t d, int bootstrap, std::uint64_t key) {
  SobolOutput out;
  for (double x : f) out.missing += !std::isfinite(x);
  out.index.resize(d);
  if (out.missing > 0 || n < 2) return out;
  std::vector<std::size_t> rows(n);
  for (std::size_t r = 0; r < n; ++r) rows[r] = r;
  std::vector<double> first, total;
  estimate(f, n, d, rows, out.mean, out.variance, first, total);
  if (!(out.variance > 0)) return out;
  out.defined = true;
  std::vector<std::vector<double>> bf(d), bt(d);
  for (int b = 0; b < bootstrap; ++b) {
    for (std::size_t r = 0; r < n; ++r)
      rows[r] = std::min(n - 1, std::size_t(uniform01(key, std::uint64_t(b) * n + r) * double(n)));
    double m, v;
    std::vector<double> f1, ft;
    estimate(f, n, d, rows, m, v, f1, ft);
    // A resample without variance (every row alike) has no indices: it
    // counts as 0, the index of nothing.
    for (std::size_t i = 0; i < d; ++i) {
      bf[i].push_back(std::isfinite(f1[i]) ? f1[i] : 0.0);
      bt[i].push_back(std::isfinite(ft[i]) ? ft[i] : 0.0);
    }
  }
  for (std::size_t i = 0; i < d; ++i) {
    SobolIndex& x = out.index[i];
    x.first = first[i], x.total = total[i];
    x.first_lo = x.first_hi = x.first, x.total_lo = x.total_hi = x.total;
    if (bootstrap > 0) {
      interval95(bf[i], x.first_lo, x.first_hi);
      interval95(bt[i], x.total_lo, x.total_hi);
    }
    x.significant = x.total_lo > 0;
  }
  return out;
}

std::optional<CellSensitivity> cell_sensitivity(const Study& st, const Cell& cell, std::size_t cell_index,
                                                std::size_t observer, const SobolDesign& design,
                                                const std::atomic<bool>* stop) {
  const ObserverChoice& obs = st.observers[observer];
  const std::size_t n = design.a.size(), d = design.inputs.size(), points = n * (d + 2);
  const auto spec_of = [&](std::size_t k) {
    return make_instance(st, cell, cell_index, design_point(design, k), design_sample(design, k), obs);
  };
  CellSensitivity s;
  // The simulations, the cell's sensored reference first.
  const std::optional<CellDrives> sim = simulate_drives(st, cell, cell_index, obs, points, spec_of, true, stop);
  if (!sim) return std::nullopt;
  s.feasible = feasible(st, cell, sim->sensored);
  for (const InstanceResult& r : sim->drives) s.failure.push_back(is_unstable(r.m.outcome) ? 1.0 : 0.0);
  // The growth rates, where the drives can be linearized.
  const std::string obstacle = linearization_obstacle(st);
  bool machine_only = true;
  for (Quantity q : design.inputs) machine_only = machine_only && quantity_info(q).kind != QuantityInfo::Kind::additive;
  if (!obstacle.empty())
    s.growth_absent = "the nominal drive has " + obstacle;
  else if (!machine_only)
    s.growth_absent = "inverter and sensor errors have no equilibrium to linearize about";
  if (s.growth_absent.empty()) {
    s.growth.assign(points, kNaN);
    const DriveConfig cfg = block_config(st, obs);
    const LinearOptions opt = tolerance_options(st);
    const OperatingPoint op{cell.omega, cell.torque};
    std::atomic<bool> stopped{false};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points, 16), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t k = r.begin(); k != r.end(); ++k) {
        if (stop && stop->load(std::memory_order_relaxed)) {
          stopped = true;
          return;
        }
        InstanceSpec spec = spec_of(k);
        // The linearization is of the drive that has the error.
        if (spec.plant_step_at >= 0) {
          spec.plant_machine = spec.plant_after;
          spec.plant_step_at = -1;
        }
        const LinearResult lr = linearize(spec, cfg, op, opt);
        if (lr.equilibrium && lr.n_eig > 0 && std::isfinite(lr.max_real)) s.growth[k] = lr.max_real;
      }
    });
    if (stopped) return std::nullopt;
  }
  const std::uint64_t key = stream_key(st.seed, 0x50b01, cell_index, observer);
  s.failure_indices = sobol_indices(s.failure, n, d, st.tolerance.bootstrap, key);
  if (s.growth_absent.empty()) s.growth_indices = sobol_indices(s.growth, n, d, st.tolerance.bootstrap, key);
  return s;
}

const std::vector<std::string>& sensitivity_columns() {
  static const std::vector<std::string> cols = {
      "speed",    "torque",   "observer", "omega",    "output",   "error",    "unit",        "samples",
      "mean",     "variance", "first",    "first_lo", "first_hi", "total",    "total_lo",    "total_hi",
      "significant", "missing", "absent"};
  return cols;
}

std::vector<std::string> sensitivity_rows(const Cell& cell, const ObserverChoice& obs,
                                          const SobolDesign& design, const CellSensitivity& s) {
  const auto n = number_text;
  std::vector<std::string> rows;
  for (int output = 0; output < 2; ++output) {
    const SobolOutput& o = output == 0 ? s.failure_indices : s.growth_indices;
    // Why an output has no indices: the cell not reached, the drives not
    // linearizable, points without an equilibrium, or no variance.
    std::string absent;
    if (!s.feasible)
      absent = "infeasible";
    else if (output == 1 && !s.growth_absent.empty())
      absent = "not_linearizable";
    else if (o.missing > 0)
      absent = "no_equilibrium";
    else if (!o.defined)
      absent = "no_variance";
    const bool have = absent.empty();
    for (std::size_t i = 0; i < design.inputs.size(); ++i) {
      const Quantity q = design.inputs[i];
      std::string row = n(cell.speed_given) + "," + n(cell.torque) + "," + obs.label + "," + n(cell.omega);
      const SobolIndex& x = have ? o.index[i] : SobolIndex{};
      const bool measured = absent.empty() || absent == "no_variance";
      for (const std::string& f :
           {std::string(output == 0 ? "failure" : "growth"), std::string(quantity_key(q)), std::string(deviation_unit(q)),
            std::to_string(design.a.size()), measured ? n(o.mean) : std::string(), measured ? n(o.variance) : std::string(),
            have ? n(x.first) : std::string(), have ? n(x.first_lo) : std::string(), have ? n(x.first_hi) : std::string(),
            have ? n(x.total) : std::string(), have ? n(x.total_lo) : std::string(), have ? n(x.total_hi) : std::string(),
            std::string(have && x.significant ? "1" : "0"), std::to_string(o.missing), absent}) {
        row += ',';
        row += f;
      }
      rows.push_back(row + "\n");
    }
  }
  return rows;
}

}  // namespace imr::engine
