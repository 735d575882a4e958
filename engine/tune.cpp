#include "engine/tune.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include <nlopt.hpp>
#include <tbb/parallel_for.h>

#include "engine/draws.h"
#include "engine/linear_scans.h"
#include "engine/map.h"
#include "kernels/linear_noise.h"

namespace imr::engine {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The machine's uncertain quantities: the box's axes (the inverter's and
// sensors' have no equilibrium to linearize about and stay nominal).
constexpr Quantity kMachineQuantities[] = {Quantity::Rs,       Quantity::Rr, Quantity::Lm,         Quantity::Lsigma_s,
                                           Quantity::Lsigma_r, Quantity::J,  Quantity::temperature};

LinearOptions tune_options(const Study& st) {
  LinearOptions o;
  o.analysis = Analysis::closed_loop;
  o.tol = st.linear.tolerance;
  return o;
}

// Halton's point k (from 1) in d dimensions: starts spread over the cube.
double halton(int k, int base) {
  double f = 1, r = 0;
  for (int i = k; i > 0; i /= base) {
    f /= base;
    r += f * (i % base);
  }
  return r;
}

nlopt::algorithm algorithm_of(TuneSpec::Method m) {
  switch (m) {
    case TuneSpec::Method::sbplx: return nlopt::LN_SBPLX;
    case TuneSpec::Method::neldermead: return nlopt::LN_NELDERMEAD;
    case TuneSpec::Method::cobyla: return nlopt::LN_COBYLA;
    case TuneSpec::Method::bobyqa: return nlopt::LN_BOBYQA;
    case TuneSpec::Method::direct: return nlopt::GN_DIRECT_L;
    case TuneSpec::Method::crs2: return nlopt::GN_CRS2_LM;
  }
  return nlopt::LN_SBPLX;
}

bool is_global(TuneSpec::Method m) { return m == TuneSpec::Method::direct || m == TuneSpec::Method::crs2; }

}  // namespace

TuneProblem::TuneProblem(const Study& st) : st_(st) {
  const TuneSpec& t = st.tune;
  for (std::size_t o = 0; o < st.observers.size(); ++o)
    if (st.observers[o].label == t.observer) observer_ = o;
  const ObserverChoice& obs = st.observers[observer_];
  with_observer(obs.observer, [&]<class O>() {
    for (const std::string& k : t.keys) key_index_.push_back(key_index(O::keys, k));
  });
  // A key that is a number or a name (filter_bandwidth) holds a name, or 0
  // for the rules' choice, as a value <= 0: its number in force is the
  // companion key the rules resolve it to (filter_bandwidth_value).
  with_observer(obs.observer, [&]<class O>() {
    for (std::size_t i = 0; i < key_index_.size(); ++i) {
      const std::size_t k = std::size_t(key_index_[i]);
      double v = obs.keys[k];
      if (O::keys[k].kind == KeyKind::number_or_name && !(v > 0)) {
        const int resolved = key_index(O::keys, t.keys[i] + "_value");
        v = resolved >= 0 ? obs.keys[std::size_t(resolved)] : v;
      }
      study_values_.push_back(v);
    }
  });
  cells_ = make_cells(st);
  SampleDraw nominal;
  for (int q = 0; q < kQuantityCount; ++q) nominal.q[q] = nominal_value(st, Quantity(q));
  std::vector<Quantity> axes;
  for (Quantity q : kMachineQuantities)
    if (half_width(st, q) > 0) axes.push_back(q);
  corners_.push_back(nominal);
  if (!axes.empty())
    for (unsigned mask = 0; mask < (1u << axes.size()); ++mask) {
      SampleDraw d = nominal;
      for (std::size_t a = 0; a < axes.size(); ++a)
        d.q[int(axes[a])] += ((mask >> a) & 1 ? 1 : -1) * half_width(st, axes[a]);
      corners_.push_back(d);
    }
}

ObserverChoice TuneProblem::observer_with(const std::vector<double>& x) const {
  ObserverChoice o = st_.observers[observer_];
  for (std::size_t k = 0; k < key_index_.size(); ++k) o.keys[std::size_t(key_index_[k])] = x[k];
  return o;
}

TuneScore TuneProblem::score(const std::vector<double>& x, const std::atomic<bool>* stop) const {
  const TuneSpec& t = st_.tune;
  const ObserverChoice obs = observer_with(x);
  const DriveConfig cfg = block_config(st_, obs);
  const LinearOptions opt = tune_options(st_);
  const auto stopped = [&] { return stop && stop->load(std::memory_order_relaxed); };
  // The drive of a corner at a point, as imrobust run builds it for that draw
  // (the plant's error present from the start, as the tolerance's).
  const auto drive = [&](const Cell& cell, std::size_t index, std::size_t corner) {
    InstanceSpec s = make_instance(st_, cell, index, corners_[corner], 0, obs);
    if (s.plant_step_at >= 0) s.plant_machine = s.plant_after, s.plant_step_at = -1;
    return s;
  };
  // Every corner at one point, from the exact model's equilibrium (the plant
  // is the same for every corner where the model carries the errors);
  // `each` sees every result until it returns false.
  const auto corners_at = [&](const Cell& cell, std::size_t index, const auto& each) {
    const OperatingPoint op{cell.omega, cell.torque};
    const InstanceSpec nominal = drive(cell, index, 0);
    ExactStart start;
    if (st_.perturb_model) start = exact_start(nominal, cfg, op, opt);
    for (std::size_t j = 0; j < corners_.size(); ++j)
      if (!each(j, linearize(j == 0 ? nominal : drive(cell, index, j), cfg, op, opt,
                             st_.perturb_model ? &start : nullptr)))
        return;
  };

  TuneScore s;
  // Per cell: excluded (beyond the limits at nominal), not stable at some
  // corner, or its worst max Re(s) ramped over the band.
  std::vector<double> value(cells_.size(), kNaN);
  std::vector<char> unstable(cells_.size(), 0);
  tbb::parallel_for(std::size_t(0), cells_.size(), [&](std::size_t c) {
    if (stopped()) return;
    double worst = -std::numeric_limits<double>::infinity();
    bool excluded = false;
    corners_at(cells_[c], c, [&](std::size_t j, const LinearResult& r) {
      if (j == 0 && r.cls == LinearClass::out_of_range) {
        excluded = true;
        return false;
      }
      if (r.cls != LinearClass::stable) {
        unstable[c] = 1;
        return false;
      }
      worst = std::max(worst, r.max_real);
      return true;
    });
    if (excluded) return;
    value[c] = unstable[c] ? 1.0 : t.band > 0 ? std::clamp(0.5 + worst / (2 * t.band), 0.0, 1.0) : 0.0;
  });
  if (stopped()) return {kNaN};
  double sum = 0;
  for (std::size_t c = 0; c < cells_.size(); ++c) {
    if (std::isnan(value[c])) continue;
    ++s.cells;
    s.unstable_cells += unstable[c];
    sum += value[c];
  }
  s.area = s.cells ? sum / s.cells : kNaN;

  // Up to rated speed both ways (0.1 to 1 p.u., every 0.1, beyond the grid
  // as well), +-rated torque: stable at every corner; at rated speed the
  // bias and (forward, motoring) the noise gain. Both signs of the speed:
  // a constant k_f is not symmetric in it.
  const double rated = std::fabs(st_.linear.headline.torque);
  s.rated_stable = true;
  for (int k = 1; k <= 10 && s.rated_stable; ++k)
    for (const auto& [sign, torque] : {std::pair{1.0, rated}, {1.0, -rated}, {-1.0, rated}, {-1.0, -rated}}) {
      const double w = sign * 0.1 * k;
      const Cell cell{w, w, torque};
      corners_at(cell, 0, [&](std::size_t j, const LinearResult& r) {
        if (r.cls != LinearClass::stable) {
          s.rated_stable = false;
          return false;
        }
        if (k < 10) return true;
        s.rated_bias = std::max(s.rated_bias, std::fabs(r.speed_bias));
        if (j == 0 && w > 0 && torque > 0) s.noise_gain = speed_noise_gain(drive(cell, 0, 0), cfg, {w, torque}, r);
        return true;
      });
    }
  if (!s.rated_stable) s.noise_gain = kNaN;

  s.headline_omega_s = kNaN;
  if (t.objective == TuneSpec::Objective::headline) {
    const LinearHeadlineSpec& hl = st_.linear.headline;
    std::vector<double> speeds;
    const long n_scan = std::lround((hl.speed_from - hl.speed_to) / hl.speed_step);
    for (long k = 0; k <= n_scan; ++k) speeds.push_back(hl.speed_from - hl.speed_step * double(k));
    const Headline h = scan_min_omega_s(hl.torque, speeds, [&](double w, int& n, const auto& on_stable) {
      LinearResult last;
      last.cls = LinearClass::stable;
      corners_at(Cell{w, w, hl.torque}, 0, [&](std::size_t, const LinearResult& r) {
        ++n;
        last = r;
        if (r.cls != LinearClass::stable) return false;
        on_stable(r);
        return true;
      });
      return last;
    });
    if (h.found) s.headline_omega_s = std::fabs(h.omega_s);
  }

  // The objective, and the constraints' excess.
  double excess = s.rated_stable ? 0 : 1;
  if (t.max_noise_gain > 0)
    excess += std::isfinite(s.noise_gain) ? std::max(0.0, s.noise_gain / t.max_noise_gain - 1) : 1;
  if (t.max_bias > 0) excess += std::max(0.0, s.rated_bias / t.max_bias - 1);
  s.feasible = excess == 0;
  const double base = t.objective == TuneSpec::Objective::unstable_area
                          ? s.area
                          : std::isfinite(s.headline_omega_s) ? s.headline_omega_s
                                                            : 1 + std::fabs(st_.linear.headline.speed_from);
  s.objective = base + (s.feasible ? 0 : 10 + excess);
  return s;
}

TuneRun optimize_keys(const TuneSpec& spec, const std::vector<double>& x0, std::uint64_t seed,
                      const std::function<TuneScore(const std::vector<double>&)>& score,
                      const std::function<void(const TuneEvaluation&)>& on_eval, const std::atomic<bool>* stop) {
  const std::size_t d = spec.keys.size();
  const auto key_value = [&](const std::vector<double>& u) {
    std::vector<double> x(d);
    for (std::size_t k = 0; k < d; ++k) x[k] = spec.lower[k] + std::clamp(u[k], 0.0, 1.0) * (spec.upper[k] - spec.lower[k]);
    return x;
  };
  TuneRun run;
  double best = std::numeric_limits<double>::infinity();
  int start = 0;
  struct Context {
    std::function<double(const std::vector<double>&)> f;
  } ctx;
  ctx.f = [&](const std::vector<double>& u) {
    if (stop && stop->load()) throw nlopt::forced_stop();
    TuneEvaluation e;
    e.index = int(run.evaluations.size());
    e.start = start;
    e.x = key_value(u);
    e.score = score(e.x);
    if (std::isnan(e.score.objective)) throw nlopt::forced_stop();  // the score saw the stop
    if (e.score.objective < best) {
      best = e.score.objective;
      run.best = std::size_t(e.index);
      e.best_so_far = true;
    }
    run.evaluations.push_back(e);
    if (on_eval) on_eval(run.evaluations.back());
    return e.score.objective;
  };
  const auto objective = [](const std::vector<double>& u, std::vector<double>&, void* data) {
    return static_cast<Context*>(data)->f(u);
  };
  nlopt::srand(seed);
  const bool global = is_global(spec.method);
  const int starts = global ? 1 : spec.starts;
  for (start = 0; start < starts; ++start) {
    const int budget = spec.evaluations / starts + (start == 0 ? spec.evaluations % starts : 0);
    if (budget <= 0) continue;
    std::vector<double> u(d);
    for (std::size_t k = 0; k < d; ++k) {
      static constexpr int kPrimes[] = {2, 3, 5, 7, 11, 13, 17, 19};
      u[k] = start == 0 ? std::clamp((x0[k] - spec.lower[k]) / (spec.upper[k] - spec.lower[k]), 0.0, 1.0)
                        : halton(start, kPrimes[k % 8]);
    }
    nlopt::opt o(algorithm_of(spec.method), unsigned(d));
    o.set_lower_bounds(0.0);
    o.set_upper_bounds(1.0);
    o.set_min_objective(objective, &ctx);
    o.set_maxeval(budget);
    o.set_xtol_abs(1e-4);
    if (!global) o.set_initial_step(0.2);
    double minf = 0;
    try {
      o.optimize(u, minf);
    } catch (const nlopt::forced_stop&) {
      run.interrupted = true;
      break;
    } catch (const nlopt::roundoff_limited&) {
      // Converged as far as rounding allows: the run's evaluations stand.
    }
  }
  return run;
}

std::string tune_csv(const TuneSpec& spec, const TuneRun& run) {
  std::string s = "evaluation,start";
  for (const std::string& k : spec.keys) s += "," + k;
  s += ",objective,unstable_area,unstable_cells,cells,headline_omega_s,noise_gain,rated_bias,rated_stable,feasible,"
       "best_so_far\n";
  for (const TuneEvaluation& e : run.evaluations) {
    // Field by field: GCC 12 warns (-Wrestrict, a false positive) on "literal" + std::string&&.
    const auto field = [&](const std::string& v) { s.append(",").append(v); };
    s += std::to_string(e.index);
    field(std::to_string(e.start));
    for (double x : e.x) field(number_text(x));
    const TuneScore& c = e.score;
    for (double v : {c.objective, c.area}) field(number_text(v));
    field(std::to_string(c.unstable_cells));
    field(std::to_string(c.cells));
    for (double v : {c.headline_omega_s, c.noise_gain, c.rated_bias}) field(number_text(v));
    for (bool v : {c.rated_stable, c.feasible, e.best_so_far}) field(v ? "1" : "0");
    s += "\n";
  }
  return s;
}

}  // namespace imr::engine
