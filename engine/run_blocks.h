// The block loop for one lane type; included only by the per-width
// translation units (run_f64.cpp, run_f32.cpp) that instantiate it.
#pragma once

#include <cmath>
#include <memory>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/run.h"
#include "engine/slices.h"
#include "kernels/folded.h"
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
  // The lanes' specs are kept for a plant step (made once: spec_of draws).
  std::vector<InstanceSpec> specs;
  specs.reserve(W);
  for (std::size_t lane = 0; lane < W; ++lane) {
    // Missing lanes repeat the last instance; their results are dropped.
    specs.push_back(plan.spec_of(grp.slots[first_slot + std::min(lane, count - 1)]));
    load_lane<O>(*block, int(lane), specs.back());
  }
  WindowMeans<L> means;
  means.window_start = grp.config.window_start;
  // The horizon in slices (engine/slices.h) so a stop request is seen
  // within milliseconds even for long horizons; a stopped block is dropped
  // whole.
  // The default drive and observers run folded (kernels/folded.h).
  long end = 0;
  with_folded<O>(grp.config, block->opt, [&](const auto& cfg, const auto& opt) {
    end = run_in_slices<O>(
        *block, cfg, opt, plan.steps, specs.front().plant_step_at, means,
        [&] {
          for (std::size_t lane = 0; lane < W; ++lane) step_plant_lane(*block, int(lane), specs[lane]);
        },
        [&](long first) { return first == 0 || !plan.stop || !plan.stop->load(std::memory_order_relaxed); });
  });
  if (end < 0) return false;
  if (plan.steps_executed) *plan.steps_executed += (long long)(end) * (long long)(count);
  if (plan.lane_use) {
    long long live = 0;
    for (std::size_t lane = 0; lane < count; ++lane) {
      // A lane frozen at sample k ran samples 0..k (k found it diverged).
      const double at = double(lane_get(block->m.diverged_at, int(lane)));
      live += std::isfinite(at) ? std::min<long long>(end, std::llround(at / grp.config.Ts) + 1) : end;
    }
    plan.lane_use->run += (long long)(end) * (long long)(W);
    plan.lane_use->live += live;
  }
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
      with_observer(grp.observer,
                    [&]<class O>() { done = run_job<L, O>(plan, grp, job.first, job.count); });
      if (!done) return;
    }
  });
}

}  // namespace imr::engine
