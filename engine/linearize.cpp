// imrobust linearize: kernels/linear.h over the study's grid (every observer,
// every cell) and along its sweeps. Each cell is one task writing its own
// slot; files are written from the slots in a fixed order (observer, torque,
// speed; sweep, observer, value, eigenvalue), so they are byte-identical for
// any number of threads.
#include "engine/linearize.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include "engine/commands.h"
#include "engine/map.h"
#include "engine/output.h"
#include "engine/render.h"
#include "engine/samples.h"
#include "engine/study.h"
#include "kernels/linear.h"

namespace imr::engine {

namespace fs = std::filesystem;

const std::vector<std::string>& linear_map_columns() {
  static const std::vector<std::string> cols = {
      "speed",     "torque",        "max_real", "spectral_radius", "class",         "speed_bias",
      "least_damping", "omega_s",   "dc_sign",  "observer",        "omega",         "omega_hat",
      "dc_gain",   "least_damping_freq", "torque_e", "equilibrium", "newton_iterations", "n_eig"};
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
  static const char* names[] = {"speed", "torque", "k_c", "c_alpha", "c_psi", "gamma", "gamma1", "filter_bw",
                                "Rs_ratio", "Rr_ratio", "Lm_ratio", "Lsigma_ratio"};
  for (int k = 0; k < 12; ++k)
    if (n == names[k]) return SweepParam(k);
  throw std::runtime_error("unknown sweep parameter " + n);
}

// The nominal drive of an observer: the study's machine (model = plant),
// controller, inverter and sensors, the observer's gains. Linearization has
// no samples: model errors enter through Rs_ratio.. sweeps.
InstanceSpec nominal_instance(const Study& st, const ObserverChoice& obs) {
  InstanceSpec spec = paper_instance();
  spec.plant_machine = st.machine;
  spec.model_machine = st.machine;
  spec.p.control = st.control;
  spec.p.inverter = st.inverter;
  spec.p.sensors = st.sensors;
  spec.p.gains = obs.gains;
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

std::string map_csv_text(const Study& st, const std::vector<Cell>& cells, const std::vector<LinearResult>& res,
                         const std::vector<char>& done) {
  std::string s;
  const auto& cols = linear_map_columns();
  for (std::size_t k = 0; k < cols.size(); ++k) s += (k ? "," : "") + cols[k];
  s += "\n";
  const auto n = number_text;
  for (std::size_t o = 0; o < st.observers.size(); ++o)
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const std::size_t slot = o * cells.size() + c;
      if (!done[slot]) continue;
      const LinearResult& r = res[slot];
      s += n(cells[c].speed_given) + "," + n(cells[c].torque) + "," + n(r.max_real) + "," + n(r.spectral_radius) +
           "," + linear_class_name(r.cls) + "," + n(r.speed_bias) + "," + n(r.least_damping) + "," + n(r.omega_s) +
           "," + std::to_string(r.dc_sign) + "," + st.observers[o].label + "," + n(cells[c].omega) + "," +
           n(r.omega_hat) + "," + n(r.dc_gain) + "," + n(r.least_damping_freq) + "," + n(r.torque) + "," +
           (r.equilibrium ? "1" : "0") + "," + std::to_string(r.newton_iterations) + "," + std::to_string(r.n_eig) +
           "\n";
    }
  return s;
}

std::string spectra_csv_text(const Study& st, const std::vector<SweepTask>& tasks, const std::vector<LinearResult>& res,
                             const std::vector<OperatingPoint>& ops, const std::vector<char>& done) {
  std::string s;
  const auto& cols = spectra_columns();
  for (std::size_t k = 0; k < cols.size(); ++k) s += (k ? "," : "") + cols[k];
  s += "\n";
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

int linearize_command(const LinearizeArgs& a, const std::atomic<bool>* stop) {
  Study st;
  try {
    st = load_study(a.study, a.sets);
  } catch (const StudyError& e) {
    for (const StudyIssue& i : e.issues) std::cerr << i.text() << "\n";
    std::cerr << "imrobust: " << e.issues.size() << " problem" << (e.issues.size() == 1 ? "" : "s")
              << " in the study; nothing was run\n";
    return kExitBadInput;
  }
  try {
    const fs::path dir = a.out.empty() ? fs::path("out") / st.name : fs::path(a.out);
    fs::create_directories(dir);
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

    const std::size_t n_map = n_obs * n_cells, n_all = n_map + tasks.size();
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
        } else {
          const std::size_t t = k - n_map;
          const LinearSweep& sw = st.linear.sweeps[tasks[t].sweep];
          InstanceSpec s = specs[tasks[t].observer];
          DriveConfig c = cfgs[tasks[t].observer];
          OperatingPoint op{sw.speed, sw.torque};
          for (const std::string& p : sw.params) apply_sweep_param(s, c, op, sweep_param_of(p), tasks[t].value);
          sweep_ops[t] = op;
          results[k] = linearize(s, c, op, opt);
        }
        done[k] = 1;
        finished.fetch_add(1, std::memory_order_relaxed);
      }
    });
    // The headline number per observer (kernels/linear.h): the smallest
    // |omega_s| at which rated regenerating torque (-0.74 p.u.) is held
    // linearly stable for every model error of the tolerance set (Rs, Rr
    // +-10 %, Lm +-5 %: 9 corners with the nominal point), speeds scanned from
    // 0.6 p.u. down to -0.1 in steps of 0.0025.
    std::vector<Headline> headlines(n_obs);
    const std::vector<ModelError> box = tolerance_box(0.1, 0.1, 0.05, 0);
    std::vector<double> scan;
    for (int k = 0; k <= 280; ++k) scan.push_back(0.6 - 0.0025 * k);
    if (!(stop && stop->load()))
      tbb::parallel_for(std::size_t(0), n_obs, [&](std::size_t o) {
        headlines[o] = headline_min_omega_s(specs[o], cfgs[o], -0.74, scan, box, opt);
      });
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const bool interrupted = stop && stop->load();

    std::vector<char> map_done(done.begin(), done.begin() + std::ptrdiff_t(n_map));
    std::vector<LinearResult> map_res(results.begin(), results.begin() + std::ptrdiff_t(n_map));
    std::vector<char> sw_done(done.begin() + std::ptrdiff_t(n_map), done.end());
    std::vector<LinearResult> sw_res(results.begin() + std::ptrdiff_t(n_map), results.end());

    std::vector<std::string> files = {"linear_map.csv"};
    write_atomically(dir / "linear_map.csv", map_csv_text(st, cells, map_res, map_done));
    if (!tasks.empty()) {
      write_atomically(dir / "spectra.csv", spectra_csv_text(st, tasks, sw_res, sweep_ops, sw_done));
      files.push_back("spectra.csv");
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
    nlohmann::json observers = nlohmann::json::array();
    for (const ObserverChoice& o : st.observers) observers.push_back(o.label);
    nlohmann::json j;
    j["tool"] = "imrobust";
    j["command"] = "linearize";
    j["study_name"] = st.name;
    j["study_file"] = st.source;
    j["study"] = st.resolved;
    j["overrides"] = st.overrides;
    j["observers"] = observers;
    j["linear"] = {{"analysis", st.linear.closed_loop ? "closed_loop" : "estimator"},
                   {"tolerance", st.linear.tolerance},
                   {"Ts_pu", st.base_config.Ts},
                   {"classes", counts},
                   {"scope", "nominal drive (model = plant), ideal inverter and sensors in the linearization: dead "
                             "time and current offsets break rotational invariance and have no equilibrium to "
                             "linearize about; only the simulation maps (imrobust run) cover them. [uncertainty] "
                             "and [mc] are not used; model errors enter through the *_ratio sweeps"},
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
        {"what", "smallest |omega_s| (rad per p.u. time) at which T = -0.74 p.u. is held linearly stable for every "
                 "model error of the set; speeds scanned from 0.6 down to -0.1 p.u., step 0.0025; 'speed' is the "
                 "lowest stable speed, 'first_failure_speed' the one below where some error is not stable"},
        {"torque", -0.74},
        {"tolerance_set", "Rs, Rr of the model +-10 %, Lm +-5 % (8 corners and the nominal point)"},
        {"observers", head}};
    j["counts"] = {{"cells", n_cells}, {"observers", n_obs}, {"map_cells", n_map}, {"sweep_points", tasks.size()}};
    j["build"] = build_info(st);
    j["files"] = files;
    j["linear_map_columns"] = linear_map_columns();
    if (!tasks.empty()) j["spectra_columns"] = spectra_columns();
    j["complete"] = !interrupted;
    j["run"] = {{"threads", threads},
                {"wall_time_s", wall},
                {"cells_per_s", wall > 0 ? double(finished.load()) / wall : 0.0}};
    write_atomically(dir / "manifest.json", j.dump(2) + "\n");
    if (interrupted) {
      std::cerr << "imrobust: interrupted; finished cells are in " << (dir / "linear_map.csv").string() << "\n";
      return kExitInterrupted;
    }
    if (a.render && st.render) {
      // The CSVs are the result; an image that cannot be drawn is a warning.
      try {
        const std::vector<std::string> pngs = render_linear_directory(dir, a.quiet);
        if (!pngs.empty()) {
          for (const std::string& p : pngs) j["files"].push_back(p);
          write_atomically(dir / "manifest.json", j.dump(2) + "\n");
        }
      } catch (const std::exception& e) {
        std::cerr << "imrobust: warning: no images drawn: " << e.what() << "\n";
      }
    }
    if (!a.quiet)
      for (std::size_t o = 0; o < n_obs; ++o)
        std::cerr << "imrobust: " << st.observers[o].label << ": headline min |omega_s| at T = -0.74 over the tolerance set: "
                  << (headlines[o].found ? number_text(std::fabs(headlines[o].omega_s)) : std::string("none (unstable at 0.6)"))
                  << " (speed " << headlines[o].speed << ")\n";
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
