#include "bench/hot_loops.h"

namespace imr::bench {

#define IMR_BENCH_DEFINE_LOOP(TAG, LANE, KIND)                                                        \
  extern "C" [[gnu::noinline, gnu::flatten]] long imr_loop_##TAG##_##KIND(Block<LANE>& b, const DriveConfig& cfg, \
                                                                          long first, long steps) {    \
    NoTrace sink;                                                                                      \
    return run_block_t<LANE, FullOrder<ObserverKind::KIND>, NoTrace>(b, cfg, first, steps, sink);         \
  }
#define IMR_BENCH_DEFINE_LOOPS(TAG, LANE) IMR_BENCH_DEFINE_LOOP(TAG, LANE, afo) IMR_BENCH_DEFINE_LOOP(TAG, LANE, nafo)

IMR_BENCH_DEFINE_LOOPS(f64x1, F64x1)
IMR_BENCH_DEFINE_LOOPS(f64x8, F64x8)
IMR_BENCH_DEFINE_LOOPS(f64x16, F64x16)
IMR_BENCH_DEFINE_LOOPS(f32x16, F32x16)
IMR_BENCH_DEFINE_LOOPS(f32x32, F32x32)

// The same loops with the default configuration as a compile-time constant:
// every block-uniform branch folds away, so the loop body is the straight-line
// code of one step (bench/compare counts its instructions and feeds it to
// llvm-mca). Timed as kernel_folded/... to show what folding the config buys.
namespace {
constexpr DriveConfig kDefaultConfig{};
constexpr FullOrderOptions kDefaultOptions{};  // k_c is a parameter, not an option
}  // namespace

#define IMR_BENCH_DEFINE_FOLDED(TAG, LANE)                                                                      \
  extern "C" [[gnu::noinline, gnu::flatten]] long imr_folded_##TAG##_afo(Block<LANE>& b, const DriveConfig&,   \
                                                                          long first, long steps) {             \
    NoTrace sink;                                                                                                \
    static constexpr DriveConfig cfg = kDefaultConfig;                                                           \
    return run_block_t<LANE, FullOrderAfo, NoTrace>(b, cfg, kDefaultOptions, first, steps, sink);                 \
  }

IMR_BENCH_DEFINE_FOLDED(f64x1, F64x1)
IMR_BENCH_DEFINE_FOLDED(f64x8, F64x8)
IMR_BENCH_DEFINE_FOLDED(f64x16, F64x16)
IMR_BENCH_DEFINE_FOLDED(f32x16, F32x16)
IMR_BENCH_DEFINE_FOLDED(f32x32, F32x32)

}  // namespace imr::bench

namespace imr::bench {
// Two independent blocks stepped in one loop body: the second block's step is
// work the core can overlap with the first's dependency chains (the
// independent-work lever of issue 17, measured as kernel_pair/...).
extern "C" [[gnu::noinline, gnu::flatten]] long imr_pair_f64x8_afo(Block<F64x8>& a, Block<F64x8>& b, long first,
                                                                  long steps) {
  NoTrace sink;
  static constexpr DriveConfig cfg = kDefaultConfig;
  for (long k = first; k < first + steps; ++k) {
    drive_step<F64x8, FullOrderAfo, NoTrace>(a, cfg, kDefaultOptions, k, sink);
    drive_step<F64x8, FullOrderAfo, NoTrace>(b, cfg, kDefaultOptions, k, sink);
  }
  return first + steps;
}
}  // namespace imr::bench
