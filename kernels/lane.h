// Lane types: one kernel source serves a scalar reference, SIMD widths and
// the dual-number lane. Kernel code is written against the free functions
// below and never names a width; a lane's width is a property of its type.
#pragma once

#include <cmath>
#include <cstdint>
#include <experimental/simd>
#include <type_traits>

namespace imr {

namespace stdx = std::experimental;

template <class T, int W>
using Simd = stdx::fixed_size_simd<T, W>;

// Traits: scalar type, mask type, the 64-bit integer lane used by the
// counter-based RNG, and the width.
template <class L>
struct LaneTraits;

template <class T>
  requires std::is_floating_point_v<T>
struct LaneTraits<T> {
  using scalar = T;
  using mask = bool;
  using u64 = std::uint64_t;
  static constexpr int width = 1;
};

template <class T, int W>
struct LaneTraits<Simd<T, W>> {
  using scalar = T;
  using mask = typename Simd<T, W>::mask_type;
  using u64 = Simd<std::uint64_t, W>;
  static constexpr int width = W;
};

template <class L>
using scalar_t = typename LaneTraits<L>::scalar;
template <class L>
using mask_t = typename LaneTraits<L>::mask;
template <class L>
using u64_t = typename LaneTraits<L>::u64;
template <class L>
inline constexpr int width_v = LaneTraits<L>::width;

// A constant in the lane's precision. Needed because stdx::simd<float> refuses
// a double broadcast (it is not value-preserving).
template <class L>
[[gnu::always_inline]] inline L splat(double x) {
  return L(static_cast<scalar_t<L>>(x));
}

// ---- scalar overloads (the reference lane) ---------------------------------

template <class T>
  requires std::is_floating_point_v<T>
[[gnu::always_inline]] inline T select(bool m, T a, T b) {
  return m ? a : b;
}
[[gnu::always_inline]] inline std::uint64_t select(bool m, std::uint64_t a, std::uint64_t b) {
  return m ? a : b;
}
template <class T>
  requires std::is_floating_point_v<T>
[[gnu::always_inline]] inline T lane_sqrt(T x) {
  return std::sqrt(x);  // IEEE correctly rounded: identical to vsqrtpd
}
template <class T>
  requires std::is_floating_point_v<T>
[[gnu::always_inline]] inline T lane_abs(T x) {
  return std::fabs(x);
}
template <class T>
  requires std::is_floating_point_v<T>
[[gnu::always_inline]] inline T lane_min(T a, T b) {
  return b < a ? b : a;  // same operand order as the SIMD min below
}
template <class T>
  requires std::is_floating_point_v<T>
[[gnu::always_inline]] inline T lane_max(T a, T b) {
  return a < b ? b : a;
}
[[gnu::always_inline]] inline bool any_of(bool m) { return m; }
[[gnu::always_inline]] inline bool all_of(bool m) { return m; }
[[gnu::always_inline]] inline bool none_of(bool m) { return !m; }
template <class T>
  requires std::is_floating_point_v<T>
[[gnu::always_inline]] inline bool is_finite(T x) {
  return x - x == T(0);  // false for NaN and infinities, no libm
}

template <class T>
  requires std::is_floating_point_v<T>
inline T lane_get(T x, int) {
  return x;
}
template <class T>
  requires std::is_floating_point_v<T>
inline void lane_set(T& x, int, T v) {
  x = v;
}
inline std::uint64_t lane_get(std::uint64_t x, int) { return x; }
inline void lane_set(std::uint64_t& x, int, std::uint64_t v) { x = v; }
inline bool lane_get(bool m, int) { return m; }

// Unsigned 64-bit integer to a uniform number in [0, 1) of the lane's type.
template <class L>
  requires std::is_floating_point_v<L>
[[gnu::always_inline]] inline L uniform_from_bits(std::uint64_t bits) {
  if constexpr (std::is_same_v<L, double>)
    return static_cast<double>(static_cast<std::int64_t>(bits >> 11)) * 0x1.0p-53;
  else
    return static_cast<float>(static_cast<std::int64_t>(bits >> 40)) * 0x1.0p-24f;
}

// ---- SIMD overloads ---------------------------------------------------------

template <class T, int W>
[[gnu::always_inline]] inline Simd<T, W> select(typename Simd<T, W>::mask_type m, Simd<T, W> a,
                                                Simd<T, W> b) {
  where(m, b) = a;
  return b;
}
template <class T, int W>
[[gnu::always_inline]] inline Simd<T, W> lane_sqrt(Simd<T, W> x) {
  return stdx::sqrt(x);
}
template <class T, int W>
[[gnu::always_inline]] inline Simd<T, W> lane_abs(Simd<T, W> x) {
  return stdx::abs(x);
}
template <class T, int W>
[[gnu::always_inline]] inline Simd<T, W> lane_min(Simd<T, W> a, Simd<T, W> b) {
  return select(b < a, b, a);
}
template <class T, int W>
[[gnu::always_inline]] inline Simd<T, W> lane_max(Simd<T, W> a, Simd<T, W> b) {
  return select(a < b, b, a);
}
template <class M>
  requires stdx::is_simd_mask_v<M>
[[gnu::always_inline]] inline bool any_of(const M& m) {
  return stdx::any_of(m);
}
template <class M>
  requires stdx::is_simd_mask_v<M>
[[gnu::always_inline]] inline bool all_of(const M& m) {
  return stdx::all_of(m);
}
template <class M>
  requires stdx::is_simd_mask_v<M>
[[gnu::always_inline]] inline bool none_of(const M& m) {
  return stdx::none_of(m);
}
template <class T, int W>
[[gnu::always_inline]] inline typename Simd<T, W>::mask_type is_finite(Simd<T, W> x) {
  return x - x == Simd<T, W>(0);
}

template <class T, int W>
inline T lane_get(const Simd<T, W>& x, int k) {
  return x[k];
}
template <class T, int W>
inline void lane_set(Simd<T, W>& x, int k, T v) {
  x[k] = v;
}
template <class M>
  requires stdx::is_simd_mask_v<M>
inline bool lane_get(const M& m, int k) {
  return m[k];
}

template <class L>
  requires stdx::is_simd_v<L>
[[gnu::always_inline]] inline L uniform_from_bits(u64_t<L> bits) {
  constexpr int W = width_v<L>;
  using I = Simd<std::int64_t, W>;
  if constexpr (std::is_same_v<scalar_t<L>, double>) {
    return stdx::static_simd_cast<L>(stdx::static_simd_cast<I>(bits >> 11)) * L(0x1.0p-53);
  } else {
    // int64 -> float directly is exact here (24 significant bits).
    return stdx::static_simd_cast<L>(stdx::static_simd_cast<I>(bits >> 40)) * L(0x1.0p-24f);
  }
}

// Round to nearest (ties to even) without libm: adding and subtracting
// 1.5 * 2^(mantissa bits) forces the rounding in the FPU. Valid for |x| below
// 2^51 (double) or 2^22 (float); -ffp-contract=off keeps it from being folded.
template <class L>
[[gnu::always_inline]] inline L round_nearest(L x) {
  const L magic = std::is_same_v<scalar_t<L>, double> ? splat<L>(6755399441055744.0)
                                                        : splat<L>(12582912.0);
  L y = x + magic;
  return y - magic;
}

}  // namespace imr
