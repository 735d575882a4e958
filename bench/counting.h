// A counting lane: a double that tallies every operation the kernel asks of
// it. Instantiating the drive step once on `Counted` gives the operations per
// instance-step from the kernel's own source, not from a hand count.
//
// Include this header BEFORE any kernels/ header other than lane.h, so the
// overloads below are visible where the kernel templates are defined.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

#include "kernels/lane.h"

namespace imr {

// One tally. A "flop" here is an IEEE add, subtract, multiply, divide or
// square root (each one operation, as a SIMD lane executes it).
struct OpCounts {
  long add = 0, sub = 0, mul = 0, div = 0, sqrt = 0;
  long neg = 0, abs = 0;   // sign-bit operations (xor/and in SIMD), not flops
  long cmp = 0;            // comparisons (vcmppd into a mask)
  long select = 0;         // blends (select, and the selects inside min/max)
  long mask = 0;           // mask logic: and, or, not
  long flops() const { return add + sub + mul + div + sqrt; }
  OpCounts& operator-=(const OpCounts& o) {
    add -= o.add, sub -= o.sub, mul -= o.mul, div -= o.div, sqrt -= o.sqrt;
    neg -= o.neg, abs -= o.abs, cmp -= o.cmp, select -= o.select, mask -= o.mask;
    return *this;
  }
};

inline OpCounts& op_counts() {
  static thread_local OpCounts c;
  return c;
}

struct CMask {
  bool b = false;
  CMask() = default;
  CMask(bool x) : b(x) {}  // NOLINT: load_lane assigns `true`
  friend CMask operator&(CMask x, CMask y) { return ++op_counts().mask, CMask(x.b && y.b); }
  friend CMask operator|(CMask x, CMask y) { return ++op_counts().mask, CMask(x.b || y.b); }
  friend CMask operator!(CMask x) { return ++op_counts().mask, CMask(!x.b); }
};

struct Counted {
  double v = 0;
  Counted() = default;
  Counted(double x) : v(x) {}  // NOLINT: splat<L>(c) constructs from the scalar
  explicit operator double() const { return v; }

  friend Counted operator+(Counted x, Counted y) { return ++op_counts().add, Counted(x.v + y.v); }
  friend Counted operator-(Counted x, Counted y) { return ++op_counts().sub, Counted(x.v - y.v); }
  friend Counted operator*(Counted x, Counted y) { return ++op_counts().mul, Counted(x.v * y.v); }
  friend Counted operator/(Counted x, Counted y) { return ++op_counts().div, Counted(x.v / y.v); }
  friend Counted operator-(Counted x) { return ++op_counts().neg, Counted(-x.v); }
  Counted& operator+=(Counted y) { return *this = *this + y; }
  friend CMask operator<(Counted x, Counted y) { return ++op_counts().cmp, CMask(x.v < y.v); }
  friend CMask operator>(Counted x, Counted y) { return ++op_counts().cmp, CMask(x.v > y.v); }
  friend CMask operator<=(Counted x, Counted y) { return ++op_counts().cmp, CMask(x.v <= y.v); }
  friend CMask operator>=(Counted x, Counted y) { return ++op_counts().cmp, CMask(x.v >= y.v); }
  friend CMask operator==(Counted x, Counted y) { return ++op_counts().cmp, CMask(x.v == y.v); }
};
static_assert(sizeof(Counted) == sizeof(double));

template <>
struct LaneTraits<Counted> {
  using scalar = double;
  using mask = CMask;
  using u64 = std::uint64_t;
  static constexpr int width = 1;
};

// The lane API, mirroring what the SIMD overloads in lane.h execute.
inline Counted select(CMask m, Counted a, Counted b) { return ++op_counts().select, m.b ? a : b; }
inline Counted lane_sqrt(Counted x) { return ++op_counts().sqrt, Counted(std::sqrt(x.v)); }
inline Counted lane_abs(Counted x) { return ++op_counts().abs, Counted(std::fabs(x.v)); }
inline Counted lane_min(Counted a, Counted b) { return select(b < a, b, a); }  // as Simd: cmp + blend
inline Counted lane_max(Counted a, Counted b) { return select(a < b, b, a); }
inline bool any_of(CMask m) { return m.b; }
inline bool all_of(CMask m) { return m.b; }
inline bool none_of(CMask m) { return !m.b; }
inline CMask is_finite(Counted x) { return x - x == Counted(0.0); }
inline Counted lane_get(Counted x, int) { return x; }
inline void lane_set(Counted& x, int, Counted v) { x = v; }
inline bool lane_get(CMask m, int) { return m.b; }
// Only instantiated by the noise path (the benchmarks run without noise).
template <class L>
  requires std::is_same_v<L, Counted>
inline L uniform_from_bits(std::uint64_t bits) {
  return Counted(double(static_cast<std::int64_t>(bits >> 11))) * Counted(0x1.0p-53);
}

inline std::string format_counts(const OpCounts& c, double per) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "flops %.1f (add %.1f sub %.1f mul %.1f div %.1f sqrt %.1f) cmp %.1f select %.1f mask %.1f neg %.1f abs %.1f",
                c.flops() / per, c.add / per, c.sub / per, c.mul / per, c.div / per, c.sqrt / per, c.cmp / per,
                c.select / per, c.mask / per, c.neg / per, c.abs / per);
  return buf;
}

}  // namespace imr
