// Load-torque and speed-reference profiles: piecewise-linear in time with up
// to kKnots knots, per lane. Constant, steps (two knots at one time), ramps
// and reversals are all special cases; before the first knot the first value
// holds, after the last knot the last value.
#pragma once

#include <array>
#include <vector>

#include "kernels/lane.h"

namespace imr {

inline constexpr int kKnots = 6;

template <class L>
struct Profile {
  std::array<L, kKnots> t;
  std::array<L, kKnots> v;
  std::array<L, kKnots> inv_dt;  // 1/(t[k]-t[k-1]); 0 for steps and unused knots
};

struct ProfilePoint {
  double t, v;
};

// Fills lane `lane` of `p` from points sorted by time (at most kKnots).
template <class L>
void set_profile_lane(Profile<L>& p, int lane, const std::vector<ProfilePoint>& pts) {
  using S = scalar_t<L>;
  const int n = int(pts.size());
  for (int k = 0; k < kKnots; ++k) {
    const ProfilePoint& q = pts[k < n ? k : n - 1];
    lane_set(p.t[k], lane, S(q.t));
    lane_set(p.v[k], lane, S(q.v));
    double inv = 0;
    if (k > 0 && k < n && pts[k].t > pts[k - 1].t) inv = 1.0 / (pts[k].t - pts[k - 1].t);
    lane_set(p.inv_dt[k], lane, S(inv));
  }
}

template <class L>
[[gnu::always_inline]] inline L profile_value(const Profile<L>& p, const L& t) {
  const L zero = splat<L>(0.0), one = splat<L>(1.0);
  L v = p.v[0];
  for (int k = 1; k < kKnots; ++k) {
    const L ramp = (t - p.t[k - 1]) * p.inv_dt[k];
    const L frac = select(t >= p.t[k], one, select(t > p.t[k - 1], ramp, zero));
    v = v + (p.v[k] - p.v[k - 1]) * frac;
  }
  return v;
}

}  // namespace imr
