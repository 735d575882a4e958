// Forward-mode dual number with N seeded directions, carried in SIMD lanes.
// Lets the same kernel source produce exact Jacobians (linearized analysis)
// without a dynamic AutoDiffScalar, which would allocate in the step.
#pragma once

#include "kernels/lane.h"

namespace imr {

template <int N>
struct Dual {
  using D = Simd<double, N>;
  double v = 0;
  D d = D(0.0);

  Dual() = default;
  Dual(double value) : v(value) {}  // NOLINT: constants enter kernels implicitly
  Dual(double value, D deriv) : v(value), d(deriv) {}
  static Dual variable(double value, int direction) {
    Dual x(value);
    x.d[direction] = 1.0;
    return x;
  }

  Dual& operator+=(const Dual& o) { return *this = *this + o; }
  Dual& operator-=(const Dual& o) { return *this = *this - o; }
  Dual& operator*=(const Dual& o) { return *this = *this * o; }
  Dual& operator/=(const Dual& o) { return *this = *this / o; }

  friend Dual operator+(const Dual& a, const Dual& b) { return {a.v + b.v, a.d + b.d}; }
  friend Dual operator-(const Dual& a, const Dual& b) { return {a.v - b.v, a.d - b.d}; }
  friend Dual operator-(const Dual& a) { return {-a.v, -a.d}; }
  friend Dual operator*(const Dual& a, const Dual& b) { return {a.v * b.v, a.d * b.v + a.v * b.d}; }
  friend Dual operator/(const Dual& a, const Dual& b) {
    const double q = a.v / b.v;
    return {q, (a.d - q * b.d) / b.v};
  }
  friend bool operator<(const Dual& a, const Dual& b) { return a.v < b.v; }
  friend bool operator>(const Dual& a, const Dual& b) { return a.v > b.v; }
  friend bool operator<=(const Dual& a, const Dual& b) { return a.v <= b.v; }
  friend bool operator>=(const Dual& a, const Dual& b) { return a.v >= b.v; }
  friend bool operator==(const Dual& a, const Dual& b) { return a.v == b.v; }
};

template <int N>
struct LaneTraits<Dual<N>> {
  using scalar = double;
  using mask = bool;
  using u64 = std::uint64_t;
  static constexpr int width = 1;
};

template <int N>
inline Dual<N> select(bool m, const Dual<N>& a, const Dual<N>& b) {
  return m ? a : b;
}
template <int N>
inline Dual<N> lane_sqrt(const Dual<N>& x) {
  const double r = std::sqrt(x.v);
  return {r, x.d * (0.5 / r)};
}
template <int N>
inline Dual<N> lane_abs(const Dual<N>& x) {
  return x.v < 0 ? -x : x;
}
template <int N>
inline Dual<N> lane_min(const Dual<N>& a, const Dual<N>& b) {
  return b < a ? b : a;
}
template <int N>
inline Dual<N> lane_max(const Dual<N>& a, const Dual<N>& b) {
  return a < b ? b : a;
}
template <int N>
inline bool is_finite(const Dual<N>& x) {
  return x.v - x.v == 0.0;
}
template <int N>
inline Dual<N> lane_get(const Dual<N>& x, int) {
  return x;
}
template <int N>
inline void lane_set(Dual<N>& x, int, const Dual<N>& v) {
  x = v;
}
template <int N>
inline void lane_set(Dual<N>& x, int, double v) {
  x = Dual<N>(v);
}
template <class L>
inline constexpr bool is_dual_v = false;
template <int N>
inline constexpr bool is_dual_v<Dual<N>> = true;

template <class L>
  requires is_dual_v<L>
inline L uniform_from_bits(std::uint64_t bits) {
  return L(uniform_from_bits<double>(bits));
}
// Rounding has zero derivative almost everywhere.
template <int N>
inline Dual<N> round_nearest(const Dual<N>& x) {
  return Dual<N>(round_nearest<double>(x.v));
}

}  // namespace imr
