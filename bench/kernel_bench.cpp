// Kernel throughput (instance-steps/s), against this machine's measured FMA
// peak and the hand-written scalar C++ peer, in one run.
//
//   kernel/<variant>/<plant>/<lane>/threads:<T>         the drive kernel
//   kernel_folded/afo/<default plant>/<lane>/threads:1  the same, DriveConfig{} a compile-time constant
//   kernel_pair/afo/<default plant>/f64x8/threads:1     the folded loop on two blocks in one loop body
//   scalar_peer/<variant>/<plant>/threads:<T>           peer (b), bench/scalar_peer.h
//   observer/<name>/<plant>/<lane>/threads:<T>          every registered observer
//   peak/<fma_f64|fma_f32|muladd_f64>/threads:<T>       arithmetic peak
// <plant>: the kernel's default (context plant_default) and rk4x4 (the
// default before it), bench_plants().
//
// Counters: items_per_second = instance-steps/s; ns_per_inst_step;
// GFLOP/s from the counted flops per instance-step (bench/counting.h);
// flops_per_step, div/sqrt/select per step; active = fraction of lanes not
// frozen at the end (frozen lanes still cost).
#include <benchmark/benchmark.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <cstdio>
#include <string>
#include <vector>

#include "bench/counts.h"
#include "bench/hot_loops.h"
#include "bench/peak.h"
#include "bench/peer_from_spec.h"

using namespace imr;
using namespace imr::bench;

namespace {

constexpr int kBlocksPerThread = 4;  // each thread its own blocks, stepped one after another
constexpr long kStepsPerRep = 256;   // samples per block per repetition

// Runs work(t) for t = 0..threads-1, one task per thread, inside an arena of
// exactly `threads` threads.
template <class Work>
void on_threads(tbb::task_arena& arena, int threads, Work&& work) {
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, threads, 1),
        [&](const tbb::blocked_range<int>& r) {
          for (int t = r.begin(); t != r.end(); ++t) work(t);
        },
        tbb::static_partitioner());
  });
}

void set_rate_counters(benchmark::State& st, double items, const StepCounts& c) {
  st.SetItemsProcessed(int64_t(items));
  st.counters["ns_per_inst_step"] = benchmark::Counter(items * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  st.counters["GFLOP/s"] = benchmark::Counter(items * c.flops * 1e-9, benchmark::Counter::kIsRate);
  st.counters["flops_per_step"] = c.flops;
  st.counters["div_per_step"] = c.div;
  st.counters["sqrt_per_step"] = c.sqrt;
  st.counters["select_per_step"] = c.select;
}

template <class L>
void bm_kernel(benchmark::State& st, Variant v, PlantSetting ps, int threads, StepCounts counts, bool folded) {
  const DriveConfig cfg = variant_config(v, ps);
  const LoopFn<L> loop = folded ? Loops<L>::folded() : Loops<L>::get(variant_kind(v));
  const int nb = kBlocksPerThread * threads;
  std::vector<Block<L>> blocks;
  for (int b = 0; b < nb; ++b) blocks.push_back(population_block<L>(v, long(b) * width_v<L>, cfg.Ts));
  tbb::task_arena arena(threads);
  long k = 0;
  for (auto _ : st) {
    on_threads(arena, threads, [&](int t) {
      for (int b = t * kBlocksPerThread; b < (t + 1) * kBlocksPerThread; ++b) loop(blocks[b], cfg, k, kStepsPerRep);
    });
    k += kStepsPerRep;
    benchmark::ClobberMemory();
  }
  double active = 0;
  for (const Block<L>& b : blocks)
    for (int l = 0; l < width_v<L>; ++l) active += lane_get(b.active, l);
  st.counters["active"] = active / double(nb * width_v<L>);
  set_rate_counters(st, double(st.iterations()) * nb * kStepsPerRep * width_v<L>, counts);
}

// The folded default loop on two blocks at a time (imr_pair_f64x8_afo).
void bm_pair(benchmark::State& st, PlantSetting ps, StepCounts counts) {
  const DriveConfig cfg = variant_config(Variant::afo, ps);
  const int nb = kBlocksPerThread;
  std::vector<Block<F64x8>> blocks;
  for (int b = 0; b < nb; ++b) blocks.push_back(population_block<F64x8>(Variant::afo, long(b) * 8, cfg.Ts));
  long k = 0;
  for (auto _ : st) {
    for (int b = 0; b + 1 < nb; b += 2) imr_pair_f64x8_afo(blocks[b], blocks[b + 1], k, kStepsPerRep);
    k += kStepsPerRep;
    benchmark::ClobberMemory();
  }
  set_rate_counters(st, double(st.iterations()) * nb * kStepsPerRep * 8, counts);
}

// A registered observer (kernels/observers.h) on the classical-AFO
// population, its keys at their defaults: every observer is benchmarked the
// moment it is registered.
template <class L, class O>
void bm_observer(benchmark::State& st, PlantSetting ps, int threads, StepCounts counts) {
  const DriveConfig cfg = variant_config(Variant::afo, ps);
  const int nb = kBlocksPerThread * threads;
  std::vector<BlockFor<L, O>> blocks;
  for (int b = 0; b < nb; ++b) {
    std::vector<InstanceSpec> specs;
    for (int k = 0; k < width_v<L>; ++k) {
      specs.push_back(with_observer_of<O>(population_instance(Variant::afo, long(b) * width_v<L> + k, cfg.Ts)));
    }
    blocks.push_back(make_block<L, O>(specs));
  }
  tbb::task_arena arena(threads);
  long k = 0;
  for (auto _ : st) {
    on_threads(arena, threads, [&](int t) {
      for (int b = t * kBlocksPerThread; b < (t + 1) * kBlocksPerThread; ++b)
        run_block_of<O>(blocks[b], cfg, k, kStepsPerRep);
    });
    k += kStepsPerRep;
    benchmark::ClobberMemory();
  }
  double active = 0;
  for (const auto& b : blocks)
    for (int l = 0; l < width_v<L>; ++l) active += lane_get(b.active, l);
  st.counters["active"] = active / double(nb * width_v<L>);
  set_rate_counters(st, double(st.iterations()) * nb * kStepsPerRep * width_v<L>, counts);
}

void bm_scalar_peer(benchmark::State& st, Variant v, PlantSetting ps, int threads, StepCounts counts) {
  const DriveConfig cfg = variant_config(v, ps);
  const peer::Plant plant = to_peer(ps);
  const int n = kBlocksPerThread * threads;
  std::vector<peer::Params> params;
  std::vector<peer::State> states;
  for (int i = 0; i < n; ++i) {
    const InstanceSpec s = population_instance(v, i, cfg.Ts);
    params.push_back(to_peer(s, v));
    states.push_back(to_peer_state(s));
  }
  tbb::task_arena arena(threads);
  long k = 0;
  for (auto _ : st) {
    on_threads(arena, threads, [&](int t) {
      for (int i = t * kBlocksPerThread; i < (t + 1) * kBlocksPerThread; ++i)
        for (long s = k; s < k + kStepsPerRep; ++s) peer::step(params[i], states[i], s, cfg.Ts, plant);
    });
    k += kStepsPerRep;
    benchmark::ClobberMemory();
  }
  double active = 0;
  for (const peer::State& s : states) active += s.active;
  st.counters["active"] = active / n;
  set_rate_counters(st, double(st.iterations()) * n * kStepsPerRep, counts);
}

void bm_peak(benchmark::State& st, double (*fn)(long), double flops_per_iter, int threads) {
  constexpr long kIters = 1 << 16;
  tbb::task_arena arena(threads);
  std::vector<double> sink(threads);
  for (auto _ : st) {
    on_threads(arena, threads, [&](int t) { sink[t] += fn(kIters); });
    benchmark::DoNotOptimize(sink.data());
  }
  st.counters["GFLOP/s"] =
      benchmark::Counter(double(st.iterations()) * threads * kIters * flops_per_iter * 1e-9, benchmark::Counter::kIsRate);
}

template <class L>
void register_lane(const char* lane, Variant v, const PlantSetting& ps, int threads, bool folded = false) {
  const std::string name = std::string(folded ? "kernel_folded/" : "kernel/") + variant_name(v) + "/" + ps.name() +
                           "/" + lane + "/threads:" + std::to_string(threads);
  benchmark::RegisterBenchmark(name.c_str(), bm_kernel<L>, v, ps, threads, count_step(v, ps), folded)->UseRealTime();
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  // The cheapest plant discretization within the error budget (same choice
  // for every variant here; bench/count_ops prints the whole table).
  const std::vector<PlantChoice> cand = plant_candidates(Variant::afo, kBudgetSteps);
  const PlantChoice cheap = cheapest_plant(cand, kPlantErrorBudget);
  benchmark::AddCustomContext("plant_default", PlantSetting{}.name());
  benchmark::AddCustomContext("peak_isa", peak_isa());
  benchmark::AddCustomContext("peak_flops_per_cycle", std::to_string(peak_flops_per_cycle()));
  benchmark::AddCustomContext("plant_budget", std::to_string(kPlantErrorBudget));
  benchmark::AddCustomContext("plant_cheapest", cheap.setting.name());
  benchmark::AddCustomContext("plant_cheapest_error", std::to_string(cheap.error));
  benchmark::AddCustomContext("blocks_per_thread", std::to_string(kBlocksPerThread));
  benchmark::AddCustomContext("steps_per_rep", std::to_string(kStepsPerRep));

  for (int threads : {1, 2}) {
    benchmark::RegisterBenchmark(("peak/fma_f64/threads:" + std::to_string(threads)).c_str(), bm_peak, fma_chains_f64,
                                 kFmaF64FlopsPerIter, threads)->UseRealTime();
    benchmark::RegisterBenchmark(("peak/fma_f32/threads:" + std::to_string(threads)).c_str(), bm_peak, fma_chains_f32,
                                 kFmaF32FlopsPerIter, threads)->UseRealTime();
    benchmark::RegisterBenchmark(("peak/muladd_f64/threads:" + std::to_string(threads)).c_str(), bm_peak,
                                 muladd_chains_f64, kMulAddF64FlopsPerIter, threads)->UseRealTime();
  }
  const std::vector<PlantSetting> plants = bench_plants();
  for (Variant v : kVariants)
    for (const PlantSetting& ps : plants)
      for (int threads : {1, 2}) {
        register_lane<F64x1>("f64x1", v, ps, threads);
        register_lane<F64x8>("f64x8", v, ps, threads);
        register_lane<F64x16>("f64x16", v, ps, threads);
        register_lane<F32x16>("f32x16", v, ps, threads);
        register_lane<F32x32>("f32x32", v, ps, threads);
      }
  // The default config (DriveConfig{}, its plant PlantSetting{}) folded at
  // compile time (classical AFO), one thread.
  register_lane<F64x1>("f64x1", Variant::afo, PlantSetting{}, 1, true);
  register_lane<F64x8>("f64x8", Variant::afo, PlantSetting{}, 1, true);
  register_lane<F64x16>("f64x16", Variant::afo, PlantSetting{}, 1, true);
  register_lane<F32x16>("f32x16", Variant::afo, PlantSetting{}, 1, true);
  register_lane<F32x32>("f32x32", Variant::afo, PlantSetting{}, 1, true);
  benchmark::RegisterBenchmark(("kernel_pair/afo/" + PlantSetting{}.name() + "/f64x8/threads:1").c_str(), bm_pair,
                               PlantSetting{}, count_step(Variant::afo, PlantSetting{}))
      ->UseRealTime();
  for (Variant v : kVariants)
    for (const PlantSetting& ps : plants)
      for (int threads : {1, 2})
        benchmark::RegisterBenchmark((std::string("scalar_peer/") + variant_name(v) + "/" + ps.name() +
                                      "/threads:" + std::to_string(threads)).c_str(),
                                     bm_scalar_peer, v, ps, threads, count_step(v, ps))->UseRealTime();

  for_each_observer([&]<class O>() {
    for (const PlantSetting& ps : plants) {
      const StepCounts c = count_observer_step<O>(ps);
      for (int threads : {1, 2}) {
        const auto name = [&](const char* lane) {
          return std::string("observer/") + O::name + "/" + ps.name() + "/" + lane + "/threads:" + std::to_string(threads);
        };
        benchmark::RegisterBenchmark(name("f64x8").c_str(), bm_observer<F64x8, O>, ps, threads, c)->UseRealTime();
        benchmark::RegisterBenchmark(name("f32x16").c_str(), bm_observer<F32x16, O>, ps, threads, c)->UseRealTime();
      }
    }
  });

  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
