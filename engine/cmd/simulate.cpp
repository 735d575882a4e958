// `imrobust simulate`: one cell, its samples (or one), every observer, with
// the time series of the paper's figures written to trace.csv.
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <tuple>

#include "engine/cmd/commands.h"
#include "engine/cmd/images.h"
#include "engine/durable.h"
#include "engine/figures/drive_lines.h"
#include "engine/map.h"
#include "engine/out_dir.h"
#include "engine/output.h"
#include "engine/pipeline.h"
#include "engine/figures/render.h"
#include "engine/samples.h"
#include "engine/slices.h"
#include "engine/traces.h"

namespace imr::engine {

namespace fs = std::filesystem;

namespace {

// Collects every `every`-th sample of one scalar lane as CSV rows, each
// with the extremes of the drawn series over its `every` samples (the
// figures draw that envelope: a ripple faster than the decimation then
// shows as the band it is, not as an alias). `finish()` writes the last row.
struct TraceRows {
  static constexpr bool enabled = true;
  static constexpr int kEnvelope = 8;  // omega .. psi_hat_sq, as the header's *_min, *_max
  std::string prefix;  // "observer,sample,"
  double time_scale = 1;
  int every = 1;
  std::string* out = nullptr;
  std::string row{};  // the current window's row, its extremes still open
  std::array<double, kEnvelope> lo{}, hi{};
  void operator()(long step, const Signals<double>& s) {
    const std::array<double, kEnvelope> v{s.omega, s.omega_hat, s.te, s.te_hat, s.s_omega, s.s_filt, s.psi_sq,
                                          s.psi_hat_sq};
    if (step % every == 0) {
      finish();
      const auto n = number_text;
      row = prefix + n(s.t * time_scale) + "," + n(s.omega) + "," + n(s.omega_hat) + "," + n(s.omega_ref) + "," +
            n(s.te) + "," + n(s.te_hat) + "," + n(s.s_omega) + "," + n(s.s_filt) + "," + n(s.psi_sq) + "," +
            n(s.psi_hat_sq) + "," + n(s.i_err.a) + "," + n(s.i_err.b) + "," + n(s.u.a) + "," + n(s.u.b);
      lo = hi = v;
      return;
    }
    if (row.empty()) return;
    for (std::size_t c = 0; c < v.size(); ++c) {
      // NaN wins: a lane that went NaN shows where it did.
      if (std::isnan(v[c]) || std::isnan(lo[c])) {
        lo[c] = hi[c] = NAN;
        continue;
      }
      lo[c] = std::min(lo[c], v[c]);
      hi[c] = std::max(hi[c], v[c]);
    }
  }
  void finish() {
    if (row.empty()) return;
    for (std::size_t c = 0; c < lo.size(); ++c) row.append(",").append(number_text(lo[c])).append(",").append(number_text(hi[c]));
    out->append(row).append("\n");
    row.clear();
  }
};

}  // namespace

CellTraces trace_cell(const Study& st, const Cell& cell, const std::vector<SampleDraw>& samples,
                      std::optional<int> only_sample, int max_samples, const std::atomic<bool>* stop) {
  const std::size_t n_samples = std::size_t(st.samples);
  CellTraces out;
  out.sensorless.resize(st.observers.size() * n_samples);
  out.trace =
      "observer,sample,t,omega,omega_hat,omega_ref,te,te_hat,s_omega,s_filt,psi_sq,psi_hat_sq,i_err_a,i_err_b,u_a,"
      "u_b,omega_min,omega_max,omega_hat_min,omega_hat_max,te_min,te_max,te_hat_min,te_hat_max,s_omega_min,"
      "s_omega_max,s_filt_min,s_filt_max,psi_sq_min,psi_sq_max,psi_hat_sq_min,psi_hat_sq_max\n";
  auto simulate_one = [&](const DriveConfig& cfg, const InstanceSpec& spec, const std::string& label,
                          const std::string& sample, InstanceResult& r) {
    with_observer(spec.observer, [&]<class O>() {
      BlockFor<double, O> blk{};
      load_lane<O>(blk, 0, spec);
      TraceRows sink{label + "," + sample + ",", 1.0 / st.omega_base, st.trace_every, &out.trace};
      const long end = run_in_slices<O>(
          blk, cfg, blk.opt, st.steps, spec.plant_step_at, sink, [&] { step_plant_lane(blk, 0, spec); },
          [&](long) { return !stop || !stop->load(std::memory_order_relaxed); });
      if (end < 0) {
        out.stopped = true;
        return;
      }
      sink.finish();
      out.steps_executed += end;
      r.m = lane_metrics(blk, 0, cfg, st.steps, st.thresholds);
      r.done = true;
    });
  };
  for (std::size_t o = 0; o < st.observers.size() && !out.stopped; ++o) {
    const DriveConfig cfg = block_config(st, st.observers[o]);
    for (std::size_t s = 0; s < n_samples && s < std::size_t(max_samples) && !out.stopped; ++s) {
      if (only_sample && std::size_t(*only_sample) != s) continue;
      simulate_one(cfg, make_instance(st, cell, 0, samples[s], s, st.observers[o]), st.observers[o].label,
                   std::to_string(s), out.sensorless[o * n_samples + s]);
    }
  }
  if (!out.stopped)
    simulate_one(sensored_config(st), make_sensored_instance(st, cell, 0), "sensored", "nominal", out.sensored);
  return out;
}

std::string outcome_table_md(const Study& st, const Cell& cell, const CellTraces& t) {
  const auto n = [](double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", x);
    return std::string(buf);
  };
  std::string s = "# " + st.name + " at speed " + n(cell.speed_given) + ", torque " + n(cell.torque) + " p.u.\n\n" +
                  "| observer | sample | outcome | mean speed error | max speed error | torque ripple | flux magnitude "
                  "error | flux angle error (rad) |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  const std::size_t n_samples = std::size_t(st.samples);
  for (std::size_t o = 0; o < st.observers.size(); ++o)
    for (std::size_t k = 0; k < n_samples; ++k) {
      const InstanceResult& r = t.sensorless[o * n_samples + k];
      if (!r.done) continue;
      const LaneMetrics& m = r.m;
      s += "| " + st.observers[o].label + " | " + std::to_string(k) + " | " + outcome_name(m.outcome) + " | " +
           n(m.speed_err_mean) + " | " + n(m.speed_err_max) + " | " + n(m.te_ripple) + " | " + n(m.flux_mag_err) +
           " | " + n(m.flux_angle_err) + " |\n";
    }
  return s;
}

int simulate_command(const SimulateArgs& a, const std::atomic<bool>* stop) {
  // The cell comes from the command line, in the study's grid units: say
  // so, not as an internal --set.
  const std::optional<Study> as_given = load_or_report(a.study, a.sets);
  if (!as_given) return kExitBadInput;
  const nlohmann::json& grid = as_given->resolved["grid"];
  for (const auto& [flag, v, axis] :
       {std::tuple{"--speed", a.speed, "speed"}, std::tuple{"--torque", a.torque, "torque"}}) {
    const double per_pu = grid.contains("per_pu") ? grid["per_pu"].value(axis, 1.0) : 1.0;
    if (!(std::fabs(v) <= 10 * per_pu)) {
      const std::string unit = per_pu == 1 ? "p.u." : unit_text(grid.value(std::string(axis) + "_unit", "")) + " (10 p.u.)";
      std::cerr << "imrobust: " << flag << " " << v << ": must be a finite number within +-" << 10 * per_pu << " "
                << unit << "\n";
      return kExitBadInput;
    }
  }
  std::vector<std::string> sets = a.sets;
  // The cell is given on the command line: a one-cell grid, validated like any override.
  sets.push_back("grid.speed=[" + number_text(a.speed) + "]");
  sets.push_back("grid.torque=[" + number_text(a.torque) + "]");
  std::optional<Study> loaded = load_or_report(a.study, sets);
  if (!loaded) return kExitBadInput;
  const Study st = std::move(*loaded);
  if (a.sample && (*a.sample < 0 || *a.sample >= st.samples)) {
    std::cerr << "imrobust: --sample " << *a.sample << " is outside 0.." << st.samples - 1 << "\n";
    return kExitBadInput;
  }
  const fs::path dir = a.out.empty() ? fs::path("out") / st.name / "simulate" : fs::path(a.out);
  const std::vector<std::string> writes = {"trace.csv", "instances.csv", "manifest.json"};
  try {
    check_output_dir(dir, "simulate", writes, a.force);  // before the work; nothing created yet
  } catch (const OutDirRefusal& e) {
    std::cerr << "imrobust: " << e.what() << "\n";
    return kExitBadInput;
  }
  try {
    const std::vector<Cell> cells = make_cells(st);
    const std::vector<SampleDraw> samples = draw_samples(st);
    const Cell& cell = cells.front();
    const std::size_t n_samples = std::size_t(st.samples);
    RunStats stats;
    const auto t0 = std::chrono::steady_clock::now();
    const CellTraces traced = trace_cell(st, cell, samples, a.sample, st.samples, stop);
    if (traced.stopped) {
      std::cerr << "imrobust: interrupted: nothing written\n";
      return kExitInterrupted;
    }
    stats.steps_executed = traced.steps_executed;
    CellResults res;
    res.sensorless = traced.sensorless;
    res.sensored = traced.sensored;
    const std::string& trace = traced.trace;
    try {
      lock_output_dir(dir);
      claim_output_dir(dir, "simulate", writes, a.force);
    } catch (const std::exception& e) {
      std::cerr << "imrobust: " << e.what() << "\n";
      return kExitBadInput;
    }
    stats.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    stats.threads = 1;
    std::string instances = instances_header();
    for (std::size_t o = 0; o < st.observers.size(); ++o)
      for (std::size_t s = 0; s < n_samples; ++s)
        instances += instance_row(st, st.observers[o].label, cell, 0, std::to_string(s), res.sensorless[o * n_samples + s]);
    instances += instance_row(st, "sensored", cell, 0, "nominal", res.sensored);
    write_atomically(dir / "trace.csv", trace);
    write_atomically(dir / "instances.csv", instances);
    const InstanceCounts n_instances = dense_instances(st, cells.size());
    nlohmann::json manifest = run_manifest(st, n_instances, cells.size(), "simulate",
                                           {"trace.csv", "instances.csv", "manifest.json"}, true,
                                           run_section(st, n_instances, stats));
    manifest["simulate"] = {{"speed", a.speed}, {"torque", a.torque}, {"trace_every", st.trace_every}};
    if (a.sample) manifest["simulate"]["sample"] = *a.sample;
    manifest["build"]["lane_type"] = "double";  // traces run on the scalar reference lane
    write_atomically(dir / "manifest.json", manifest.dump(2) + "\n");
    if (a.render && st.render && !draw_into_manifest(dir, manifest, [&] { return render_directory(dir, a.quiet); }))
      return kExitFailure;
    if (!a.quiet) std::cerr << "imrobust: wrote " << (dir / "trace.csv").string() << "\n";
    return kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "imrobust: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace imr::engine
