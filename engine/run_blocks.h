// The block loop for one lane type; included only by the per-width
// translation units (run_f64.cpp, run_f32.cpp) that instantiate it.
#pragma once

#include <memory>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/run.h"
#include "kernels/observers.h"

namespace imr::engine {

// Window means of plant signals, accumulated per lane by the kernel's trace
// hook (it sees every sample; only those inside the metrics window count).
template <class L>
struct WindowMeans {
  static constexpr bool enabled = true;
  long window_start = 0;
  L n{}, omega{}, psi_sq{}, te{};
  template <class S>
  [[gnu::always_inline]] void operator()(long step, const Signals<S>& s) {
    if (step < window_start) return;
    n = n + splat<L>(1.0);
    omega = omega + s.omega;
    psi_sq = psi_sq + s.psi_sq;
    te = te + s.te;
  }
};

// One job (up to W instances of one group) on observer O; false if a stop
// request dropped it.
template <class L, class O>
bool run_job(const WorkPlan& plan, const WorkGroup& grp, std::size_t first_slot, std::size_t count) {
  constexpr std::size_t W = std::size_t(width_v<L>);
  auto block = std::make_unique<BlockFor<L, O>>();
  for (std::size_t lane = 0; lane < W; ++lane) {
    // Missing lanes repeat the last instance; their results are dropped.
    const std::size_t slot = grp.slots[first_slot + std::min(lane, count - 1)];
    load_lane<O>(*block, int(lane), plan.spec_of(slot));
  }
  WindowMeans<L> means;
  means.window_start = grp.config.window_start;
  // The horizon in slices so a stop request is seen within milliseconds
  // even for long horizons (a stopped block is dropped whole). Slices are
  // multiples of 32 steps, where the kernel checks for an all-diverged
  // block, so the result is the same as one call over the horizon.
  // A plant step (the same sample for every instance of a study) ends a
  // slice; the plant's coefficients change between two calls.
  constexpr long kSlice = 4096;
  const long step_at = plan.spec_of(grp.slots[first_slot]).plant_step_at;
  long end = 0;
  for (long first = 0; first < plan.steps;) {
    if (first > 0 && plan.stop && plan.stop->load(std::memory_order_relaxed)) return false;
    if (first == step_at)
      for (std::size_t lane = 0; lane < W; ++lane)
        step_plant_lane(*block, int(lane), plan.spec_of(grp.slots[first_slot + std::min(lane, count - 1)]));
    long n = std::min(kSlice, plan.steps - first);
    if (first < step_at && step_at < first + n) n = step_at - first;
    end = run_block_of<O>(*block, grp.config, first, n, means);
    if (end < first + n || none_of(block->active)) break;
    first += n;
  }
  if (plan.steps_executed) *plan.steps_executed += (long long)(end) * (long long)(count);
  for (std::size_t lane = 0; lane < count; ++lane) {
    const std::size_t slot = grp.slots[first_slot + lane];
    InstanceResult& res = (*plan.results)[slot];
    res.m = lane_metrics(*block, int(lane), grp.config, plan.steps, plan.thresholds);
    const double n = double(lane_get(means.n, int(lane)));
    if (n > 0) {
      res.speed_true = double(lane_get(means.omega, int(lane))) / n;
      res.psi_sq = double(lane_get(means.psi_sq, int(lane))) / n;
      res.te = double(lane_get(means.te, int(lane))) / n;
    }
    res.done = true;
    if (plan.on_done) plan.on_done(slot);
  }
  return true;
}

template <class L>
void execute_plan(const WorkPlan& plan) {
  constexpr std::size_t W = std::size_t(width_v<L>);
  struct Job {
    std::size_t group, first, count;
  };
  std::vector<Job> jobs;
  for (std::size_t g = 0; g < plan.groups.size(); ++g)
    for (std::size_t k = 0; k < plan.groups[g].slots.size(); k += W)
      jobs.push_back({g, k, std::min(W, plan.groups[g].slots.size() - k)});

  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, jobs.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t j = r.begin(); j != r.end(); ++j) {
      if (plan.stop && plan.stop->load(std::memory_order_relaxed)) return;
      const Job& job = jobs[j];
      const WorkGroup& grp = plan.groups[job.group];
      bool done = true;
      with_observer(grp.config.observer,
                    [&]<class O>() { done = run_job<L, O>(plan, grp, job.first, job.count); });
      if (!done) return;
    }
  });
}

}  // namespace imr::engine
