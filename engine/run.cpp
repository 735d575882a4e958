#include "engine/run.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <numeric>
#include <stdexcept>

#include <tbb/global_control.h>
#include <tbb/info.h>

#include "engine/lanes.h"
#include "engine/progress.h"

namespace imr::engine {

// A build may leave lane types out (engine/CMakeLists.txt, IMROBUST_LANE_TYPES);
// the study reader refuses lanes this build does not have (lane_type_built).
void execute_plan(const WorkPlan& plan, Precision precision, int lanes) {
  if (precision == Precision::f64) {
#ifdef IMROBUST_LANES_F64X16
    if (lanes == 16) return execute_plan<Simd<double, 16>>(plan);
#endif
#ifdef IMROBUST_LANES_F64X8
    if (lanes == 8) return execute_plan<Simd<double, 8>>(plan);
#endif
#ifdef IMROBUST_LANES_F64X1
    if (lanes == 1) return execute_plan<double>(plan);
#endif
  } else {
#ifdef IMROBUST_LANES_F32X32
    if (lanes == 32) return execute_plan<Simd<float, 32>>(plan);
#endif
#ifdef IMROBUST_LANES_F32X16
    if (lanes == 16) return execute_plan<Simd<float, 16>>(plan);
#endif
#ifdef IMROBUST_LANES_F32X1
    if (lanes == 1) return execute_plan<float>(plan);
#endif
  }
  throw std::invalid_argument("this build has no " + lane_type_name(precision, lanes) + " kernel (it has " +
                              lane_types_built() + ")");
}

std::string lane_type_name(Precision precision, int lanes) {
  const char* t = precision == Precision::f64 ? "double" : "float";
  return lanes == 1 ? std::string(t) : "Simd<" + std::string(t) + "," + std::to_string(lanes) + ">";
}

RunStats run_cells(const Study& st, const std::vector<Cell>& cells, const std::vector<SampleDraw>& samples,
                   const std::vector<std::size_t>& todo, const RunOptions& opt,
                   const std::function<void(const CellResults&)>& on_cell) {
  const std::size_t n_obs = st.observers.size(), n_samples = std::size_t(st.samples);
  const std::size_t per_cell = n_obs * n_samples + 1;
  const int threads = opt.threads > 0 ? opt.threads : tbb::info::default_concurrency();
  // A batch holds enough blocks to keep every thread busy (the last blocks of
  // a batch leave threads idle for about one block), and no more: its size
  // fixes the memory of a run, whatever the number of cells.
  const std::size_t batch_instances = std::size_t(threads) * std::size_t(st.lanes) * 64;
  const std::size_t cells_per_batch = std::max<std::size_t>(1, batch_instances / per_cell);

  RunStats stats;
  stats.threads = threads;
  std::atomic<long long> steps_executed{0};
  std::atomic<std::size_t> cells_done{0};
  LaneUse lane_use;
  Progress progress(todo.size(), todo.size() * per_cell, opt.quiet);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const auto t0 = std::chrono::steady_clock::now();

  for (std::size_t first = 0; first < todo.size(); first += cells_per_batch) {
    if (opt.stop && opt.stop->load()) break;
    const std::size_t nb = std::min(cells_per_batch, todo.size() - first);
    const std::size_t n_sensorless = n_obs * nb * n_samples;
    // Batch slots: sensorless (observer * nb + b) * samples + sample, then
    // one sensored run per cell of the batch.
    std::vector<InstanceResult> results(n_sensorless + nb);
    WorkPlan plan;
    // The sensored runs first: a cell needs its feasibility.
    WorkGroup sensored{sensored_config(st), sensored_observer(), {}};
    for (std::size_t b = 0; b < nb; ++b) sensored.slots.push_back(n_sensorless + b);
    plan.groups.push_back(std::move(sensored));
    // Then cell-major, so cells finish (and become durable) one after the
    // other rather than all at the end of the batch: a group per observer and
    // run of `chunk` cells, chunk * samples a whole number of blocks.
    const std::size_t chunk = std::min(nb, std::size_t(st.lanes) / std::gcd(std::size_t(st.lanes), n_samples));
    for (std::size_t b0 = 0; b0 < nb; b0 += chunk) {
      const std::size_t b1 = std::min(nb, b0 + chunk);
      for (std::size_t o = 0; o < n_obs; ++o) {
        WorkGroup g{block_config(st, st.observers[o]), st.observers[o].observer, {}};
        for (std::size_t k = b0 * n_samples; k < b1 * n_samples; ++k) g.slots.push_back(o * nb * n_samples + k);
        plan.groups.push_back(std::move(g));
      }
    }
    plan.spec_of = [&](std::size_t slot) {
      if (slot >= n_sensorless) {
        const std::size_t c = todo[first + slot - n_sensorless];
        return make_sensored_instance(st, cells[c], c);
      }
      const std::size_t sample = slot % n_samples, b = (slot / n_samples) % nb, obs = slot / (n_samples * nb);
      const std::size_t c = todo[first + b];
      return make_instance(st, cells[c], c, samples[sample], sample, st.observers[obs]);
    };
    std::unique_ptr<std::atomic<std::size_t>[]> remaining(new std::atomic<std::size_t>[nb]);
    for (std::size_t b = 0; b < nb; ++b) remaining[b] = per_cell;
    plan.on_done = [&](std::size_t slot) {
      const std::size_t b = slot >= n_sensorless ? slot - n_sensorless : (slot / n_samples) % nb;
      const bool finished = --remaining[b] == 0;
      if (finished) {
        CellResults cell;
        cell.cell = todo[first + b];
        cell.sensored = results[n_sensorless + b];
        cell.sensorless.reserve(n_obs * n_samples);
        for (std::size_t o = 0; o < n_obs; ++o)
          for (std::size_t s = 0; s < n_samples; ++s) cell.sensorless.push_back(results[(o * nb + b) * n_samples + s]);
        on_cell(cell);
        ++cells_done;
      }
      progress.instance_done(finished, steps_executed.load(std::memory_order_relaxed));
    };
    plan.steps = st.steps;
    plan.thresholds = st.thresholds;
    plan.results = &results;
    plan.stop = opt.stop;
    plan.steps_executed = &steps_executed;
    plan.lane_use = &lane_use;
    execute_plan(plan, st.precision, st.lanes);
  }
  stats.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish(steps_executed.load());
  stats.steps_executed = steps_executed.load();
  stats.lane_steps_run = lane_use.run.load();
  stats.lane_steps_live = lane_use.live.load();
  stats.cells_done = cells_done.load();
  stats.interrupted = stats.cells_done < todo.size();
  return stats;
}

}  // namespace imr::engine
