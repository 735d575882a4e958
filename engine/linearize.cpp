// imrobust linearize: kernels/linear.h over the study's grid (every observer,
// every cell) and along its sweeps. Each cell is one task writing its own
// slot; files are written from the slots in a fixed order (observer, torque,
// speed; sweep, observer, value, eigenvalue), so they are byte-identical for
// any number of threads.
#include "engine/linearize.h"
#include "engine/durable.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <complex>
#include <iostream>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include "engine/commands.h"
#include "engine/map.h"
#include "engine/out_dir.h"
#include "engine/output.h"
#include "engine/pipeline.h"
#include "engine/render.h"
#include "engine/samples.h"
#include "engine/study.h"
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
  spec.p.gains = obs.gains;
  spec.observer_keys = obs.observer_keys;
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

std::string header_line(const std::vector<std::string>& cols) {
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

std::string map_csv_text(const Study& st, const std::vector<Cell>& cells, const std::vector<LinearResult>& res,
                         const std::vector<char>& done, const std::vector<McCell>& mc) {
  std::vector<std::string> cols = linear_map_columns();
  if (!mc.empty()) cols.insert(cols.end(), linear_mc_columns().begin(), linear_mc_columns().end());
  std::string s = header_line(cols);
  const auto n = number_text;
  for (std::size_t o = 0; o < st.observers.size(); ++o)
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const std::size_t slot = o * cells.size() + c;
      if (!done[slot]) continue;
      const LinearResult& r = res[slot];
      // Without an equilibrium the spectrum is the analytic warm start's
      // (kernels/linear.h), if it has one (none beyond the limits), and what
      // only an equilibrium has is empty.
      const bool eq = r.equilibrium, spec = r.n_eig > 0;
      s += n(cells[c].speed_given) + "," + n(cells[c].torque) + "," + maybe(spec, r.max_real) + "," +
           maybe(eq && std::isfinite(r.tolerance), r.tolerance) + "," + maybe(spec, r.spectral_radius) + "," + linear_class_name(r.cls) + "," + maybe(eq, r.speed_bias) + "," +
           maybe(spec, r.least_damping) + "," + maybe(eq, r.omega_s) + "," + (eq ? std::to_string(r.dc_sign) : "") +
           "," + st.observers[o].label + "," + n(cells[c].omega) + "," + maybe(eq, r.omega_hat) + "," +
           maybe(eq, r.dc_gain) + "," + maybe(spec, r.least_damping_freq) + "," + maybe(eq, r.torque) + "," +
           (eq ? "1" : "0") + "," +
           std::to_string(r.newton_iterations) + "," + std::to_string(r.n_eig);
      if (!mc.empty()) {
        const McCell& m = mc[slot];
        const double k = m.samples > 0 ? 1.0 / m.samples : 0.0;
        // The comma apart: GCC 12 warns (-Wrestrict, a false positive) on
        // "literal" + std::string&&.
        s += ',';
        s += std::to_string(m.samples) + "," + n(m.unstable * k) + "," + n(m.not_stable * k) + "," +
             n(m.no_equilibrium * k) + "," + maybe(std::isfinite(m.max_real), m.max_real);
      }
      s += "\n";
    }
  return s;
}

std::string tf_csv_text(const Study& st, const std::vector<TfTask>& tasks, const std::vector<LinearResult>& res,
                        const std::vector<std::vector<std::complex<double>>>& g, const std::vector<char>& done) {
  std::string s = header_line(adaptation_tf_columns());
  const auto n = number_text;
  for (std::size_t t = 0; t < tasks.size(); ++t) {
    if (!done[t]) continue;
    const LinearTfPoint& p = st.linear.tf[tasks[t].tf];
    const LinearResult& r = res[t];
    const std::vector<double> w = log_spaced(p.w_min, p.w_max, p.steps);
    for (std::size_t k = 0; k < g[t].size(); ++k)
      s += std::to_string(tasks[t].tf) + "," + st.observers[tasks[t].observer].label + "," + n(p.speed) + "," +
           n(p.torque) + "," + n(w[k]) + "," + n(g[t][k].real()) + "," + n(g[t][k].imag()) + "," +
           n(std::abs(g[t][k])) + "," + n(std::arg(g[t][k]) * 180 / 3.14159265358979323846) + "," + n(r.dc_gain) +
           "," + linear_class_name(r.cls) + "," + n(r.max_real) + "," + n(r.speed_bias) + "\n";
  }
  return s;
}

std::string mismatch_csv_text(const Study& st, const std::vector<MismatchTask>& tasks,
                              const std::vector<LinearResult>& res, const std::vector<char>& done) {
  std::string s = header_line(estimation_error_columns());
  const auto n = number_text;
  for (std::size_t t = 0; t < tasks.size(); ++t) {
    if (!done[t]) continue;
    const LinearMismatch& m = st.linear.mismatch[tasks[t].mismatch];
    const LinearResult& r = res[t];
    const bool eq = r.equilibrium;
    s += std::to_string(tasks[t].mismatch) + "," + st.observers[tasks[t].observer].label + "," +
         m.params[tasks[t].param] + "," + n(tasks[t].ratio) + "," + n(m.speed) + "," + n(m.torque) + "," +
         linear_class_name(r.cls) + "," + (eq ? "1" : "0") + "," + maybe(eq, r.speed_bias) + "," +
         maybe(eq, r.omega_hat) + "," + maybe(r.n_eig > 0, r.max_real) + "," + (eq ? std::to_string(r.dc_sign) : "") +
         "," + (m.closed_loop ? "closed_loop" : "estimator") + "\n";
  }
  return s;
}

std::string spectra_csv_text(const Study& st, const std::vector<SweepTask>& tasks, const std::vector<LinearResult>& res,
                             const std::vector<OperatingPoint>& ops, const std::vector<char>& done) {
  std::string s = header_line(spectra_columns());
  const auto n = number_text;
  for (std::size_t t = 0; t < tasks.size(); ++t) {
    if (!done[t]) continue;
    const LinearSweep& w = st.linear.sweeps[tasks[t].sweep];
    std::string param;
    for (const std::string& p : w.params) param += (param.empty() ? "" : "+") + p;
    const LinearResult& r = res[t];
    for (int k = 0; k < r.n_eig; ++k)
      s += std::to_string(tasks[t].sweep) + "," + st.observers[tasks[t].observer].label + "," + param + "," +
           n(tasks[t].value) + "," + std::to_string(k) + "," + n(r.s[k].real()) + "," + n(r.s[k].imag()) + "," +
           n(r.z[k].real()) + "," + n(r.z[k].imag()) + "," + n(ops[t].speed) + "," + n(ops[t].torque) + "," +
           n(r.max_real) + "," + linear_class_name(r.cls) + "," + n(r.speed_bias) + "," + std::to_string(r.dc_sign) +
           "\n";
  }
  return s;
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

static const std::vector<std::string>& linearize_files() {
  static const std::vector<std::string> files = {"linear_map.csv", "spectra.csv", "estimation_error.csv",
                                                 "adaptation_tf.csv", "manifest.json"};
  return files;
}

int linearize_command(const LinearizeArgs& a, const std::atomic<bool>* stop) {
  std::optional<Study> loaded = load_or_report(a.study, a.sets);
  if (!loaded) return kExitBadInput;
  const Study st = std::move(*loaded);
  try {
    // Beside a run's results of the same study, not over them.
    const fs::path dir = a.out.empty() ? fs::path("out") / st.name / "linear" : fs::path(a.out);
    try {
      lock_output_dir(dir);  // creates nothing where claim_output_dir refuses
      claim_output_dir(dir, "linearize", linearize_files(), a.force);
    } catch (const std::exception& e) {
      std::cerr << "imrobust: " << e.what() << "\n";
      return kExitBadInput;
    }
    const LinearOptions opt = options_of(st);
    const std::vector<Cell> cells = make_cells(st);
    const std::size_t n_obs = st.observers.size(), n_cells = cells.size();
    std::vector<InstanceSpec> specs;
    std::vector<DriveConfig> cfgs;
    for (const ObserverChoice& o : st.observers) {
      specs.push_back(nominal_instance(st, o));
      cfgs.push_back(block_config(st, o));
    }

    // Sweep tasks: sweep-major, then observer, then value.
    std::vector<SweepTask> tasks;
    for (std::size_t w = 0; w < st.linear.sweeps.size(); ++w)
      for (std::size_t o = 0; o < n_obs; ++o) {
        const LinearSweep& sw = st.linear.sweeps[w];
        if (!sw.observer.empty() && sw.observer != st.observers[o].label) continue;
        for (double v : sw.values) tasks.push_back({w, o, v});
      }

    const auto applies = [&](const std::string& label, std::size_t o) { return label.empty() || label == st.observers[o].label; };
    std::vector<TfTask> tf_tasks;
    for (std::size_t p = 0; p < st.linear.tf.size(); ++p)
      for (std::size_t o = 0; o < n_obs; ++o)
        // The adaptation loop's transfer function is of the paper's speed laws.
        if (applies(st.linear.tf[p].observer, o) && st.observers[o].config.model < 0) tf_tasks.push_back({p, o});
    std::vector<MismatchTask> mm_tasks;
    for (std::size_t m = 0; m < st.linear.mismatch.size(); ++m)
      for (std::size_t o = 0; o < n_obs; ++o)
        if (applies(st.linear.mismatch[m].observer, o))
          for (std::size_t q = 0; q < st.linear.mismatch[m].params.size(); ++q)
            for (double v : st.linear.mismatch[m].values) mm_tasks.push_back({m, o, q, v});
    std::vector<std::vector<std::complex<double>>> tf_g(tf_tasks.size());

    // Slots: map cells, sweep points, frequency-response points, mismatch points.
    const std::size_t n_map = n_obs * n_cells, n_sw_end = n_map + tasks.size(),
                      n_tf_end = n_sw_end + tf_tasks.size(), n_all = n_tf_end + mm_tasks.size();
    std::vector<LinearResult> results(n_all);
    std::vector<OperatingPoint> sweep_ops(tasks.size());
    std::vector<char> done(n_all, 0);
    std::atomic<std::size_t> finished{0};

    const int threads = a.threads > 0 ? a.threads : tbb::info::default_concurrency();
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    const auto t0 = std::chrono::steady_clock::now();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n_all, 16), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t k = r.begin(); k != r.end(); ++k) {
        if (stop && stop->load(std::memory_order_relaxed)) return;
        if (k < n_map) {
          const std::size_t o = k / n_cells, c = k % n_cells;
          results[k] = linearize(specs[o], cfgs[o], {cells[c].omega, cells[c].torque}, opt);
        } else if (k < n_sw_end) {
          const std::size_t t = k - n_map;
          const LinearSweep& sw = st.linear.sweeps[tasks[t].sweep];
          InstanceSpec s = specs[tasks[t].observer];
          DriveConfig c = cfgs[tasks[t].observer];
          OperatingPoint op{sw.speed, sw.torque};
          for (const std::string& p : sw.params) apply_sweep_param(s, c, op, sweep_param_of(p), tasks[t].value);
          sweep_ops[t] = op;
          results[k] = linearize(s, c, op, opt);
        } else if (k < n_tf_end) {
          const std::size_t t = k - n_sw_end, o = tf_tasks[t].observer;
          const LinearTfPoint& p = st.linear.tf[tf_tasks[t].tf];
          const OperatingPoint op{p.speed, p.torque};
          results[k] = linearize(specs[o], cfgs[o], op, opt);
          if (results[k].equilibrium)
            tf_g[t] = adaptation_response(specs[o], cfgs[o], op, results[k], log_spaced(p.w_min, p.w_max, p.steps),
                                          opt.analysis);
        } else {
          // The model's parameter off by the ratio, the plant nominal: the
          // equilibrium's speed error, or no equilibrium at all.
          const std::size_t t = k - n_tf_end, o = mm_tasks[t].observer;
          const LinearMismatch& m = st.linear.mismatch[mm_tasks[t].mismatch];
          InstanceSpec s = specs[o];
          ModelError e;
          const std::string& p = m.params[mm_tasks[t].param];
          (p == "Rs_ratio" ? e.Rs : p == "Rr_ratio" ? e.Rr : p == "Lm_ratio" ? e.Lm : e.Lsigma) = mm_tasks[t].ratio;
          apply_model_error(s, e);
          LinearOptions mo = opt;
          mo.analysis = m.closed_loop ? Analysis::closed_loop : Analysis::estimator;
          results[k] = linearize(s, cfgs[o], {m.speed, m.torque}, mo);
        }
        done[k] = 1;
        finished.fetch_add(1, std::memory_order_relaxed);
      }
    });
    // The headline number per observer (kernels/linear.h, [linear.headline]).
    const LinearHeadlineSpec& hl = st.linear.headline;
    std::vector<Headline> headlines(n_obs);
    const std::vector<ModelError> box = tolerance_box(hl.Rs, hl.Rr, hl.Lm, hl.Lsigma);
    std::vector<double> scan;
    const long n_scan = std::lround((hl.speed_from - hl.speed_to) / hl.speed_step);
    for (long k = 0; k <= n_scan; ++k) scan.push_back(hl.speed_from - hl.speed_step * double(k));
    if (!(stop && stop->load()))
      tbb::parallel_for(std::size_t(0), n_obs, [&](std::size_t o) {
        headlines[o] = headline_min_omega_s(specs[o], cfgs[o], hl.torque, scan, box, opt);
      });
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // Parameter Monte Carlo: every (observer, cell) over the study's samples,
    // one task per (observer, cell); counts are order-free, so the file is
    // the same for any thread count.
    std::vector<McCell> mc;
    double mc_wall = 0;
    if (st.linear.monte_carlo && !(stop && stop->load())) {
      const std::vector<SampleDraw> draws = draw_samples(st);
      mc.assign(n_map, McCell{});
      const auto t1 = std::chrono::steady_clock::now();
      tbb::parallel_for(std::size_t(0), n_map, [&](std::size_t k) {
        if (stop && stop->load(std::memory_order_relaxed)) return;
        const std::size_t o = k / n_cells, c = k % n_cells;
        const OperatingPoint op{cells[c].omega, cells[c].torque};
        // With the model perturbed the plant is the same for every sample, so
        // is the exact model's equilibrium each sample continues from.
        ExactStart start;
        if (st.perturb_model) start = exact_start(specs[o], cfgs[o], op, opt);
        McCell m;
        for (std::size_t d = 0; d < draws.size(); ++d) {
          InstanceSpec s = make_instance(st, cells[c], c, draws[d], d, st.observers[o]);
          // The linearization's scope: the model's errors only (validation
          // refuses uncertain inverter and sensor quantities).
          s.p.inverter = specs[o].p.inverter;
          s.p.sensors = specs[o].p.sensors;
          const LinearResult r = linearize(s, cfgs[o], op, opt, st.perturb_model ? &start : nullptr);
          ++m.samples;
          m.unstable += r.cls == LinearClass::unstable;
          m.not_stable += r.cls != LinearClass::stable;
          m.no_equilibrium += r.cls == LinearClass::no_equilibrium;
          if (r.n_eig > 0 && std::isfinite(r.max_real)) m.max_real = std::max(m.max_real, r.max_real);
        }
        mc[k] = m;
      });
      mc_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    }
    const bool interrupted = stop && stop->load();

    std::vector<char> map_done(done.begin(), done.begin() + std::ptrdiff_t(n_map));
    std::vector<LinearResult> map_res(results.begin(), results.begin() + std::ptrdiff_t(n_map));
    const auto part = [&](std::size_t a, std::size_t b) {
      return std::make_pair(std::vector<char>(done.begin() + std::ptrdiff_t(a), done.begin() + std::ptrdiff_t(b)),
                            std::vector<LinearResult>(results.begin() + std::ptrdiff_t(a), results.begin() + std::ptrdiff_t(b)));
    };

    std::vector<std::string> files = {"linear_map.csv"};
    write_atomically(dir / "linear_map.csv", map_csv_text(st, cells, map_res, map_done, mc));
    if (!tasks.empty()) {
      const auto [d, r] = part(n_map, n_sw_end);
      write_atomically(dir / "spectra.csv", spectra_csv_text(st, tasks, r, sweep_ops, d));
      files.push_back("spectra.csv");
    }
    if (!tf_tasks.empty()) {
      const auto [d, r] = part(n_sw_end, n_tf_end);
      write_atomically(dir / "adaptation_tf.csv", tf_csv_text(st, tf_tasks, r, tf_g, d));
      files.push_back("adaptation_tf.csv");
    }
    if (!mm_tasks.empty()) {
      const auto [d, r] = part(n_tf_end, n_all);
      write_atomically(dir / "estimation_error.csv", mismatch_csv_text(st, mm_tasks, r, d));
      files.push_back("estimation_error.csv");
    }

    // Class counts per observer (the summary a reader wants first).
    nlohmann::json counts = nlohmann::json::object();
    for (std::size_t o = 0; o < n_obs; ++o) {
      nlohmann::json c = nlohmann::json::object();
      for (int k = 0; k < kLinearClassCount; ++k) c[linear_class_name(LinearClass(k))] = 0;
      for (std::size_t i = 0; i < n_cells; ++i)
        if (map_done[o * n_cells + i]) c[linear_class_name(map_res[o * n_cells + i].cls)] = c[linear_class_name(map_res[o * n_cells + i].cls)].get<int>() + 1;
      counts[st.observers[o].label] = c;
    }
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
      const Headline& h = headlines[o];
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
                   {"sweep_points", tasks.size()}, {"tf_points", tf_tasks.size()}, {"mismatch_points", mm_tasks.size()}};
    j["build"] = build_info(st);
    j["files"] = files;
    j["linear_map_columns"] = linear_map_columns();
    if (!tasks.empty()) j["spectra_columns"] = spectra_columns();
    if (!tf_tasks.empty()) j["adaptation_tf_columns"] = adaptation_tf_columns();
    if (!mm_tasks.empty()) j["estimation_error_columns"] = estimation_error_columns();
    j["complete"] = !interrupted;
    j["run"] = {{"threads", threads},
                {"wall_time_s", wall},
                {"cells_per_s", wall > 0 ? double(finished.load()) / wall : 0.0}};
    write_atomically(dir / "manifest.json", j.dump(2) + "\n");
    if (interrupted) {
      std::cerr << "imrobust: interrupted; finished cells are in " << (dir / "linear_map.csv").string() << "\n";
      return kExitInterrupted;
    }
    if (a.render && st.render && !draw_into_manifest(dir, j, [&] { return render_linear_directory(dir, a.quiet); }))
      return kExitFailure;
    if (!a.quiet)
      for (std::size_t o = 0; o < n_obs; ++o)
        std::cerr << "imrobust: " << st.observers[o].label << ": headline min |omega_s| at T = " << number_text(hl.torque)
                  << " over the tolerance set: "
                  << (headlines[o].found ? number_text(std::fabs(headlines[o].omega_s))
                                         : "none (unstable at " + number_text(hl.speed_from) + ")")
                  << " (speed " << headlines[o].speed << ")\n";
    if (!a.quiet && st.linear.monte_carlo)
      std::cerr << "imrobust: Monte Carlo: " << st.samples << " samples x " << n_map << " cells in " << mc_wall
                << " s (" << (mc_wall > 0 ? double(n_map) * st.samples / mc_wall : 0.0) << " sample-cells/s)\n";
    if (!a.quiet)
      std::cerr << "imrobust: wrote " << (dir / "linear_map.csv").string() << " (" << n_map << " cells, "
                << tasks.size() << " sweep points, " << wall << " s, " << threads << " threads)\n";
    return kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "imrobust: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace imr::engine
