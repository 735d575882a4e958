// This machine's arithmetic peak, measured: independent dependency chains of
// zmm fused multiply-adds (enough of them to cover the FMA latency on every
// FMA pipe), and, for the kernel as compiled (-ffp-contract=off, so no FMA),
// the same for separate multiplies and adds.
#pragma once

namespace imr::bench {

// Each returns a checksum (to keep the chains alive); `iters` loop trips.
double fma_chains_f64(long iters);    // 16 chains x vfmadd231pd zmm: 256 flops per trip
double fma_chains_f32(long iters);    // 16 chains x vfmadd231ps zmm: 512 flops per trip
double muladd_chains_f64(long iters); // 12 vmulpd + 12 vaddpd chains: 192 flops per trip

inline constexpr double kFmaF64FlopsPerIter = 16 * 8 * 2;
inline constexpr double kFmaF32FlopsPerIter = 16 * 16 * 2;
inline constexpr double kMulAddF64FlopsPerIter = 24 * 8;

}  // namespace imr::bench
