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
#include "engine/sequential.h"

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

void add_run_stats(RunStats& total, const RunStats& s) {
  total.wall_seconds += s.wall_seconds;
  total.steps_executed += s.steps_executed;
  total.lane_steps_run += s.lane_steps_run;
  total.lane_steps_live += s.lane_steps_live;
  total.instances_computed += s.instances_computed;
  total.cells_done += s.cells_done;
  total.threads = s.threads;
  total.interrupted = total.interrupted || s.interrupted;
}

RunStats run_cells(const Study& st, const std::vector<Cell>& cells, const std::vector<SampleDraw>& samples,
                   const std::vector<std::size_t>& todo, const RunOptions& opt,
                   const std::function<void(const CellResults&)>& on_cell) {
  const std::size_t n_obs = st.observers.size(), n_samples = std::size_t(st.samples);
  const std::size_t per_cell = n_obs * n_samples + 1;
  const bool sequential = st.adaptive.sequential;
  // The samples each open (cell, observer) takes before its interval is
  // looked at again; a dense study takes them all in one round.
  const std::size_t round = sequential ? std::size_t(st.adaptive.round) : n_samples;
  const int threads = opt.threads > 0 ? opt.threads : tbb::info::default_concurrency();
  // A batch holds enough jobs to keep every thread busy (the last jobs of a
  // batch leave threads idle for about one job: 64 per thread keep that to a
  // percent or two), and no more: its size fixes the memory of a run, whatever
  // the number of cells. Sequential batches are sized by their first round,
  // their results by at most 16 dense batches.
  const std::size_t batch_instances = std::size_t(threads) * std::size_t(st.lanes) * kGangBlocks * 64;
  const std::size_t cells_per_batch = std::max<std::size_t>(
      1, std::min(batch_instances / (n_obs * round + 1), sequential ? 16 * batch_instances / per_cell : ~std::size_t(0)));

  RunStats stats;
  stats.threads = threads;
  std::atomic<long long> steps_executed{0}, instances_computed{0};
  std::atomic<std::size_t> cells_done{0};
  LaneUse lane_use;
  Progress progress(todo.size(), todo.size() * per_cell, st.steps, opt.quiet, opt.progress_label);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const auto t0 = std::chrono::steady_clock::now();

  for (std::size_t first = 0; first < todo.size(); first += cells_per_batch) {
    if (opt.stop && opt.stop->load()) break;
    const std::size_t nb = std::min(cells_per_batch, todo.size() - first);
    // Each cell's results so far; an observer samples a cell while it is open.
    std::vector<CellResults> batch(nb);
    std::vector<char> open(nb * n_obs, 1);
    for (std::size_t b = 0; b < nb; ++b) {
      batch[b].cell = todo[first + b];
      batch[b].sensorless.resize(n_obs * n_samples);
      batch[b].used.assign(n_obs, 0);
    }
    std::unique_ptr<std::atomic<std::size_t>[]> remaining(new std::atomic<std::size_t>[nb]);
    for (std::size_t r0 = 0; r0 < n_samples; r0 += round) {
      if (opt.stop && opt.stop->load()) break;
      const std::size_t r1 = std::min(n_samples, r0 + round);
      // The round's instances: slot -> (cell of the batch, observer, sample);
      // observer n_obs is the sensored run, in the first round.
      struct Slot {
        std::size_t b, o, s;
      };
      std::vector<Slot> slots;
      WorkPlan plan;
      for (std::size_t b = 0; b < nb; ++b) remaining[b] = 0;
      // The sensored runs first: a cell needs its feasibility.
      if (r0 == 0) {
        WorkGroup sensored{sensored_config(st), sensored_observer(), {}};
        for (std::size_t b = 0; b < nb; ++b) {
          sensored.slots.push_back(slots.size());
          slots.push_back({b, n_obs, 0});
          ++remaining[b];
        }
        plan.groups.push_back(std::move(sensored));
      }
      // Then cell-major, so cells finish (and become durable) one after the
      // other rather than all at the end of the batch: a group per observer and
      // run of `chunk` cells, chunk * samples a whole number of blocks and
      // about a job's worth of them (the lanes a job compacts, run_blocks.h).
      const std::size_t whole = std::size_t(st.lanes) / std::gcd(std::size_t(st.lanes), r1 - r0);
      const std::size_t chunk =
          std::min(nb, whole * std::max<std::size_t>(1, kGangBlocks * std::size_t(st.lanes) / (whole * (r1 - r0))));
      for (std::size_t b0 = 0; b0 < nb; b0 += chunk) {
        const std::size_t b1 = std::min(nb, b0 + chunk);
        for (std::size_t o = 0; o < n_obs; ++o) {
          WorkGroup g{block_config(st, st.observers[o]), st.observers[o].observer, {}};
          for (std::size_t b = b0; b < b1; ++b) {
            if (!open[b * n_obs + o]) continue;
            for (std::size_t s = r0; s < r1; ++s) {
              g.slots.push_back(slots.size());
              slots.push_back({b, o, s});
            }
            remaining[b] += r1 - r0;
          }
          if (!g.slots.empty()) plan.groups.push_back(std::move(g));
        }
      }
      if (slots.empty()) break;
      std::vector<InstanceResult> results(slots.size());
      plan.spec_of = [&](std::size_t slot) {
        const Slot& x = slots[slot];
        const std::size_t c = todo[first + x.b];
        if (x.o == n_obs) return make_sensored_instance(st, cells[c], c);
        return make_instance(st, cells[c], c, samples[x.s], x.s, st.observers[x.o]);
      };
      // The round of a cell is over: each open observer has used samples
      // 0..r1-1 and closes when they decide its p_unstable (or are all).
      const auto close_round = [&](std::size_t b) {
        CellResults& cell = batch[b];
        bool any_open = false;
        for (std::size_t o = 0; o < n_obs; ++o) {
          if (!open[b * n_obs + o]) continue;
          cell.used[o] = int(r1);
          int unstable = 0;
          for (std::size_t s = 0; s < r1; ++s) unstable += is_unstable(cell.sensorless[o * n_samples + s].m.outcome);
          if (r1 == n_samples || decided(unstable, int(r1), st.adaptive.levels)) {
            open[b * n_obs + o] = 0;
            progress.unplan(n_samples - r1);
          } else {
            any_open = true;
          }
        }
        if (any_open) return false;
        instances_computed += std::accumulate(cell.used.begin(), cell.used.end(), 1LL);  // and the sensored run
        on_cell(cell);
        ++cells_done;
        return true;
      };
      plan.on_done = [&](std::size_t slot) {
        const Slot& x = slots[slot];
        CellResults& cell = batch[x.b];
        (x.o == n_obs ? cell.sensored : cell.sensorless[x.o * n_samples + x.s]) = std::move(results[slot]);
        const bool finished = --remaining[x.b] == 0 && close_round(x.b);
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
  }
  stats.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish(steps_executed.load());
  stats.steps_executed = steps_executed.load();
  stats.lane_steps_run = lane_use.run.load();
  stats.lane_steps_live = lane_use.live.load();
  stats.cells_done = cells_done.load();
  stats.instances_computed = instances_computed.load();
  stats.interrupted = stats.cells_done < todo.size();
  return stats;
}

std::optional<CellDrives> simulate_drives(const Study& st, const Cell& cell, std::size_t cell_index,
                                          const ObserverChoice& obs, std::size_t count,
                                          const std::function<InstanceSpec(std::size_t)>& spec_of,
                                          bool with_sensored, const std::atomic<bool>* stop) {
  // Slot 0 is the sensored run (when asked), then the drives in order.
  const std::size_t first = with_sensored ? 1 : 0;
  WorkPlan plan;
  if (with_sensored) plan.groups.push_back({sensored_config(st), sensored_observer(), {0}});
  WorkGroup g{block_config(st, obs), obs.observer, {}};
  for (std::size_t k = 0; k < count; ++k) g.slots.push_back(first + k);
  plan.groups.push_back(std::move(g));
  std::vector<InstanceResult> results(first + count);
  plan.spec_of = [&](std::size_t slot) {
    return slot < first ? make_sensored_instance(st, cell, cell_index) : spec_of(slot - first);
  };
  plan.steps = st.steps;
  plan.thresholds = st.thresholds;
  plan.results = &results;
  plan.stop = stop;
  execute_plan(plan, st.precision, st.lanes);
  for (const InstanceResult& r : results)
    if (!r.done) return std::nullopt;
  CellDrives out;
  if (with_sensored) out.sensored = results[0];
  out.drives.assign(results.begin() + std::ptrdiff_t(first), results.end());
  return out;
}

}  // namespace imr::engine
