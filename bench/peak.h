// This machine's arithmetic peak, measured: independent dependency chains of
// zmm fused multiply-adds (enough of them to cover the FMA latency on every
// FMA pipe), and, for the kernel as compiled (-ffp-contract=off, so no FMA),
// the same for separate multiplies and adds.
#pragma once

namespace imr::bench {

// Each returns a checksum (to keep the chains alive); `iters` loop trips.
double fma_chains_f64(long iters);    // 16 chains x vfmadd231pd zmm (or 32 x ymm): 256 flops per trip
double fma_chains_f32(long iters);    // 16 chains x vfmadd231ps zmm (or 32 x ymm): 512 flops per trip
double muladd_chains_f64(long iters); // 12 vmulpd + 12 vaddpd chains: 192 flops per trip

// The vectors the chains were compiled for (this build is -march=native),
// and the f64 flops per cycle of that ISA's peak on two FMA pipes (the
// clock estimate of bench/compare): zmm 32, ymm 16, scalar doubles 4.
const char* peak_isa();
double peak_flops_per_cycle();

inline constexpr double kFmaF64FlopsPerIter = 16 * 8 * 2;
inline constexpr double kFmaF32FlopsPerIter = 16 * 16 * 2;
inline constexpr double kMulAddF64FlopsPerIter = 24 * 8;

}  // namespace imr::bench
