#include "engine/run.h"

#include <chrono>
#include <memory>

#include <tbb/global_control.h>
#include <tbb/info.h>

#include "engine/progress.h"

namespace imr::engine {

void execute_plan(const WorkPlan& plan, Precision precision, int lanes) {
  if (precision == Precision::f64) {
    if (lanes == 16) return execute_plan<Simd<double, 16>>(plan);
    if (lanes == 8) return execute_plan<Simd<double, 8>>(plan);
    return execute_plan<double>(plan);
  }
  if (lanes == 32) return execute_plan<Simd<float, 32>>(plan);
  if (lanes == 16) return execute_plan<Simd<float, 16>>(plan);
  return execute_plan<float>(plan);
}

std::string lane_type_name(Precision precision, int lanes) {
  const char* t = precision == Precision::f64 ? "double" : "float";
  return lanes == 1 ? std::string(t) : "Simd<" + std::string(t) + "," + std::to_string(lanes) + ">";
}

RunResult run_study(const Study& st, const RunOptions& opt) {
  RunResult out;
  out.cells = make_cells(st);
  out.samples = draw_samples(st);
  const std::size_t n_cells = out.cells.size(), n_obs = st.observers.size(), n_samples = std::size_t(st.samples);
  const std::size_t n_sensorless = n_obs * n_cells * n_samples;

  // Slots 0..n_sensorless-1 are the sensorless instances, the rest one
  // sensored run per cell.
  std::vector<InstanceResult> results(n_sensorless + n_cells);
  WorkPlan plan;
  // The sensored runs first: a cell's map row needs its feasibility, so an
  // interrupted run still has whole rows for the cells it finished.
  WorkGroup sensored{sensored_config(st), {}};
  for (std::size_t c = 0; c < n_cells; ++c) sensored.slots.push_back(n_sensorless + c);
  plan.groups.push_back(std::move(sensored));
  for (std::size_t o = 0; o < n_obs; ++o) {
    WorkGroup g{block_config(st, st.observers[o]), {}};
    g.slots.resize(n_cells * n_samples);
    for (std::size_t k = 0; k < g.slots.size(); ++k) g.slots[k] = o * n_cells * n_samples + k;
    plan.groups.push_back(std::move(g));
  }
  plan.spec_of = [&](std::size_t slot) {
    if (slot >= n_sensorless) {
      const std::size_t c = slot - n_sensorless;
      return make_sensored_instance(st, out.cells[c], c);
    }
    const std::size_t sample = slot % n_samples, cell = (slot / n_samples) % n_cells, obs = slot / (n_samples * n_cells);
    return make_instance(st, out.cells[cell], cell, out.samples[sample], sample, st.observers[obs]);
  };
  // Progress counts map cells, one per (observer, cell): finished when all
  // its samples are (blocks run observer-major, so whole cells finish early).
  const std::size_t n_maps = n_obs * n_cells;
  std::unique_ptr<std::atomic<int>[]> remaining(new std::atomic<int>[n_maps]);
  for (std::size_t m = 0; m < n_maps; ++m) remaining[m] = int(n_samples);
  std::atomic<long long> steps_executed{0};
  Progress progress(n_maps, results.size(), opt.quiet);
  plan.on_done = [&](std::size_t slot) {
    const bool finished = slot < n_sensorless && --remaining[slot / n_samples] == 0;
    progress.instance_done(finished, steps_executed.load(std::memory_order_relaxed));
  };
  plan.steps = st.steps;
  plan.thresholds = st.thresholds;
  plan.results = &results;
  plan.stop = opt.stop;
  plan.steps_executed = &steps_executed;

  const int threads = opt.threads > 0 ? opt.threads : tbb::info::default_concurrency();
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const auto t0 = std::chrono::steady_clock::now();
  execute_plan(plan, st.precision, st.lanes);
  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish(steps_executed.load());

  out.threads = threads;
  out.steps_executed = steps_executed.load();
  out.interrupted = opt.stop && opt.stop->load();
  out.sensored.assign(results.begin() + std::ptrdiff_t(n_sensorless), results.end());
  results.resize(n_sensorless);
  out.sensorless = std::move(results);
  return out;
}

}  // namespace imr::engine
