// The block loop for one lane type; included only by the per-width
// translation units (run_f64.cpp, run_f32.cpp) that instantiate it.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/run.h"
#include "kernels/folded.h"
#include "kernels/lane_transfer.h"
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

// The lanes of one block whose instances are its job's instances j (or
// kVacant: a padding lane, or an instance already finished), and the window
// means of each lane.
template <class L, class O>
struct GangBlock {
  static constexpr long kVacant = -1;
  std::unique_ptr<BlockFor<L, O>> block = std::make_unique<BlockFor<L, O>>();
  WindowMeans<L> means;
  std::array<long, std::size_t(width_v<L>)> instance{};
  long held() const { return long(std::count_if(instance.begin(), instance.end(), [](long j) { return j != kVacant; })); }
};

// One job: up to kGangBlocks blocks of one group's instances, stepped in
// lockstep slices of kCompactEvery samples. Between slices the instances
// that diverged are finished (a frozen lane's metrics are final from the
// sample it froze at) and the live ones are packed into the fewest blocks
// (lane compaction), so a dead lane stops costing a lane at the next slice.
// A freed lane is not refilled with a fresh instance: that would need a
// clock per lane in the step (its profiles, noise counters and metrics
// window all read the block's sample index). Every operation of the step
// is lane-wise, so each instance's result is the one it would have had in
// its first lane. False if a stop request dropped the job (the instances
// it had finished are kept).
template <class L, class O>
bool run_job(const WorkPlan& plan, const WorkGroup& grp, std::size_t first_slot, std::size_t count) {
  constexpr int W = width_v<L>;
  constexpr long kVacant = GangBlock<L, O>::kVacant;
  constexpr long kCompactEvery = 256;  // a multiple of the kernel's 32-sample check for a dead block
  // The instances' specs are kept for a plant step (made once: spec_of draws).
  std::vector<InstanceSpec> specs;
  specs.reserve(count);
  for (std::size_t j = 0; j < count; ++j) specs.push_back(plan.spec_of(grp.slots[first_slot + j]));
  std::vector<GangBlock<L, O>> gang((count + W - 1) / W);
  for (std::size_t b = 0; b < gang.size(); ++b) {
    gang[b].means.window_start = grp.config.window_start;
    for (int lane = 0; lane < W; ++lane) {
      // Padding lanes repeat the last instance and are never read.
      const std::size_t j = b * W + std::size_t(lane);
      gang[b].instance[std::size_t(lane)] = j < count ? long(j) : kVacant;
      load_lane<O>(*gang[b].block, lane, specs[std::min(j, count - 1)]);
    }
  }

  long long live = 0;  // lane-steps of instances before they froze
  const auto finish = [&](GangBlock<L, O>& g, int lane) {
    long& j = g.instance[std::size_t(lane)];
    const std::size_t slot = grp.slots[first_slot + std::size_t(j)];
    j = kVacant;
    InstanceResult& res = (*plan.results)[slot];
    res.m = lane_metrics(*g.block, lane, grp.config, plan.steps, plan.thresholds);
    // A lane frozen at sample k ran samples 0..k (k found it diverged).
    const double at = double(lane_get(g.block->m.diverged_at, lane));
    live += std::isfinite(at) ? std::min<long long>(plan.steps, std::llround(at / grp.config.Ts) + 1) : plan.steps;
    const double n = double(lane_get(g.means.n, lane));
    if (n > 0) {
      res.speed_true = double(lane_get(g.means.omega, lane)) / n;
      res.psi_sq = double(lane_get(g.means.psi_sq, lane)) / n;
      res.te = double(lane_get(g.means.te, lane)) / n;
    }
    res.done = true;
    if (plan.on_done) plan.on_done(slot);
  };
  // Finishes the frozen instances and moves live ones from the last blocks
  // into the vacant lanes of the first, dropping the blocks left empty.
  const auto compact = [&] {
    std::size_t held = 0;
    for (auto& g : gang)
      for (int lane = 0; lane < W; ++lane)
        if (g.instance[std::size_t(lane)] != kVacant) {
          if (lane_get(g.block->active, lane))
            ++held;
          else
            finish(g, lane);
        }
    const std::size_t keep = (held + W - 1) / W;
    if (keep == gang.size()) return;  // nothing to pack
    std::vector<std::pair<std::size_t, int>> into, out;  // (block, lane)
    for (std::size_t b = 0; b < gang.size(); ++b)
      for (int lane = 0; lane < W; ++lane) {
        const bool vacant = gang[b].instance[std::size_t(lane)] == kVacant;
        if (b < keep && vacant) into.push_back({b, lane});
        if (b >= keep && !vacant) out.push_back({b, lane});
      }
    for (std::size_t k = 0; k < out.size(); ++k) {
      GangBlock<L, O>& dst = gang[into[k].first];
      const GangBlock<L, O>& src = gang[out[k].first];
      const int to = into[k].second, from = out[k].second;
      move_lane(*dst.block, to, *src.block, from);
      lane_set(dst.means.n, to, lane_get(src.means.n, from));
      lane_set(dst.means.omega, to, lane_get(src.means.omega, from));
      lane_set(dst.means.psi_sq, to, lane_get(src.means.psi_sq, from));
      lane_set(dst.means.te, to, lane_get(src.means.te, from));
      dst.instance[std::size_t(to)] = src.instance[std::size_t(from)];
    }
    gang.resize(keep);
  };

  const long step_at = specs.front().plant_step_at;
  bool stopped = false;
  // The default drive and observers run folded (kernels/folded.h).
  with_folded<O>(grp.config, gang.front().block->opt, [&](const auto& cfg, const auto& opt) {
    for (long first = 0; first < plan.steps && !gang.empty();) {
      if (first > 0 && plan.stop && plan.stop->load(std::memory_order_relaxed)) {
        stopped = true;
        return;
      }
      if (first == step_at)
        for (auto& g : gang)
          for (int lane = 0; lane < W; ++lane)
            if (g.instance[std::size_t(lane)] != kVacant)
              step_plant_lane(*g.block, lane, specs[std::size_t(g.instance[std::size_t(lane)])]);
      long n = std::min(kCompactEvery - first % kCompactEvery, plan.steps - first);
      if (first < step_at && step_at < first + n) n = step_at - first;
      for (auto& g : gang) {
        const long end = run_block_t<L, O, WindowMeans<L>>(*g.block, cfg, opt, first, n, g.means);
        if (plan.steps_executed) *plan.steps_executed += (long long)(end - first) * g.held();
        if (plan.lane_use) plan.lane_use->run += (long long)(end - first) * W;
      }
      first += n;
      compact();
    }
  });
  if (!stopped)
    for (auto& g : gang)
      for (int lane = 0; lane < W; ++lane)
        if (g.instance[std::size_t(lane)] != kVacant) finish(g, lane);
  if (plan.lane_use) plan.lane_use->live += live;
  return !stopped;
}

template <class L>
void execute_plan(const WorkPlan& plan) {
  constexpr std::size_t W = std::size_t(width_v<L>);
  struct Job {
    std::size_t group, first, count;
  };
  std::vector<Job> jobs;
  for (std::size_t g = 0; g < plan.groups.size(); ++g)
    for (std::size_t k = 0; k < plan.groups[g].slots.size(); k += kGangBlocks * W)
      jobs.push_back({g, k, std::min(kGangBlocks * W, plan.groups[g].slots.size() - k)});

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
