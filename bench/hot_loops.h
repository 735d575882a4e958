// The time loops the benchmarks run, instantiated once each under plain C
// names so bench/compare can disassemble exactly the code that was timed
// (objdump -d --disassemble=imr_loop_f64x16_afo build-bench/bench/kernel_bench).
#pragma once

#include "kernels/instance.h"

namespace imr::bench {

template <class L>
using LoopFn = long (*)(Block<L>&, const DriveConfig&, long first, long steps);

template <class L>
struct Loops;  // afo, nafo: the dynamometer-mode, noise-free time loops

#define IMR_BENCH_DECLARE_LOOPS(TAG, LANE)                                                          \
  extern "C" long imr_loop_##TAG##_afo(Block<LANE>&, const DriveConfig&, long, long);               \
  extern "C" long imr_loop_##TAG##_nafo(Block<LANE>&, const DriveConfig&, long, long);              \
  extern "C" long imr_folded_##TAG##_afo(Block<LANE>&, const DriveConfig&, long, long);             \
  template <>                                                                                       \
  struct Loops<LANE> {                                                                              \
    static constexpr const char* tag = #TAG;                                                        \
    static LoopFn<LANE> get(ObserverKind k) { return k == ObserverKind::afo ? imr_loop_##TAG##_afo : imr_loop_##TAG##_nafo; } \
    static LoopFn<LANE> folded() { return imr_folded_##TAG##_afo; } /* default config, classical AFO */ \
  };

using F64x1 = double;
using F64x8 = Simd<double, 8>;
using F64x16 = Simd<double, 16>;
using F32x16 = Simd<float, 16>;
using F32x32 = Simd<float, 32>;

IMR_BENCH_DECLARE_LOOPS(f64x1, F64x1)
IMR_BENCH_DECLARE_LOOPS(f64x8, F64x8)
IMR_BENCH_DECLARE_LOOPS(f64x16, F64x16)
IMR_BENCH_DECLARE_LOOPS(f32x16, F32x16)
IMR_BENCH_DECLARE_LOOPS(f32x32, F32x32)

// Two f64x8 blocks of the default config, classical AFO, in one loop body.
extern "C" long imr_pair_f64x8_afo(Block<F64x8>& a, Block<F64x8>& b, long first, long steps);

}  // namespace imr::bench
