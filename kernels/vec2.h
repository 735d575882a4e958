// Space vectors in the stationary (alpha, beta) frame, also used as complex
// numbers (alpha = real part). j(x) rotates by +90 degrees.
#pragma once

#include "kernels/lane.h"

namespace imr {

template <class L>
struct Vec2 {
  L a{}, b{};  // alpha, beta components

  friend Vec2 operator+(const Vec2& x, const Vec2& y) { return {x.a + y.a, x.b + y.b}; }
  friend Vec2 operator-(const Vec2& x, const Vec2& y) { return {x.a - y.a, x.b - y.b}; }
  friend Vec2 operator-(const Vec2& x) { return {-x.a, -x.b}; }
  friend Vec2 operator*(const L& s, const Vec2& x) { return {s * x.a, s * x.b}; }
  friend Vec2 operator*(const Vec2& x, const L& s) { return {x.a * s, x.b * s}; }
  Vec2& operator+=(const Vec2& y) { return *this = *this + y; }
};

template <class L>
[[gnu::always_inline]] inline Vec2<L> j(const Vec2<L>& x) {
  return {-x.b, x.a};
}
// 2-D cross product x * y: a_alpha*b_beta - a_beta*b_alpha.
template <class L>
[[gnu::always_inline]] inline L cross(const Vec2<L>& x, const Vec2<L>& y) {
  return x.a * y.b - x.b * y.a;
}
template <class L>
[[gnu::always_inline]] inline L dot(const Vec2<L>& x, const Vec2<L>& y) {
  return x.a * y.a + x.b * y.b;
}
template <class L>
[[gnu::always_inline]] inline L norm2(const Vec2<L>& x) {
  return x.a * x.a + x.b * x.b;
}
// Complex product, treating Vec2 as alpha + j*beta.
template <class L>
[[gnu::always_inline]] inline Vec2<L> cmul(const Vec2<L>& x, const Vec2<L>& y) {
  return {x.a * y.a - x.b * y.b, x.a * y.b + x.b * y.a};
}
template <class L>
[[gnu::always_inline]] inline Vec2<L> select(const mask_t<L>& m, const Vec2<L>& x, const Vec2<L>& y) {
  return {select(m, x.a, y.a), select(m, x.b, y.b)};
}

}  // namespace imr
