// Counter-based randomness: every draw is a pure function of its key, so a
// lane's numbers do not depend on its block, thread or process.
// SplitMix64's finalizer needs only 64-bit multiply-low, shifts and xors, all
// of which stdx::simd vectorizes (vpmullq); Philox would need multiply-high.
#pragma once

#include <cmath>
#include <cstdint>

#include "kernels/dual.h"
#include "kernels/lane.h"

namespace imr {

template <class U>
[[gnu::always_inline]] inline U splitmix64(U z) {
  z = z + U(0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * U(0xbf58476d1ce4e5b9ull);
  z = (z ^ (z >> 27)) * U(0x94d049bb133111ebull);
  return z ^ (z >> 31);
}

// Key of one (seed, a, b, c) tuple: used for (seed, sample) parameter draws
// and for (seed, sample, cell) noise streams.
inline std::uint64_t stream_key(std::uint64_t seed, std::uint64_t a, std::uint64_t b = 0,
                                std::uint64_t c = 0) {
  std::uint64_t k = splitmix64(seed ^ 0x5851f42d4c957f2dull);
  k = splitmix64(k ^ a);
  k = splitmix64(k ^ (b + 0x632be59bd9b4e019ull));
  return splitmix64(k ^ (c + 0x2545f4914f6cdd1dull));
}

// Host-side draws (outside the step, libm allowed).
inline double uniform01(std::uint64_t key, std::uint64_t index) {
  return double(splitmix64(key ^ splitmix64(index)) >> 11) * 0x1.0p-53;
}
inline double standard_normal(std::uint64_t key, std::uint64_t index) {
  // Box-Muller on two independent uniforms; (0,1] keeps log finite.
  const double u1 = 1.0 - uniform01(key, 2 * index);
  const double u2 = uniform01(key, 2 * index + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// In-step noise, per lane: a zero-mean, unit-variance Irwin-Hall(4) variate
// built from the four 16-bit quarters of one hash. Bounded at +-3.46 sigma
// and close to Gaussian in the bulk; no transcendental needed.
template <class L>
[[gnu::always_inline]] inline L unit_noise(const u64_t<L>& lane_key, std::uint64_t step, std::uint64_t channel) {
  using U = u64_t<L>;
  const std::uint64_t counter = splitmix64(step * 8 + channel);
  const U z = splitmix64<U>(lane_key ^ U(counter));
  const U m = U(0xffffull);
  const U sum = (z & m) + ((z >> 16) & m) + ((z >> 32) & m) + ((z >> 48) & m);  // < 2^18
  // Shifted by 40, uniform_from_bits returns exactly sum / 2^24 for both
  // precisions. sum has mean 2 * 65535 and standard deviation 65536 / sqrt(3)
  // (to 1e-10), hence the centring and scaling below.
  const L s = uniform_from_bits<L>(sum << 40);
  const L mean = splat<L>(2.0 * 65535.0 / 65536.0 / 256.0);
  const L scale = splat<L>(256.0 * 1.7320508075688772);
  return (s - mean) * scale;
}

}  // namespace imr
