// Streaming per-lane metrics over the final window, and the outcome classes
// decided from them. Accumulation is in the step; classification and the
// logarithms run once per lane at the end (outside the step).
#pragma once

#include <cmath>
#include <limits>

#include "kernels/lane.h"

namespace imr {

template <class L>
struct MetricAccum {
  L n1, n2;             // samples in the first and second half of the window
  L err_sq1, err_sq2;   // sums of the estimation-error norm squared, per half
  L speed_err_sum;      // sum of (omega_hat - omega)
  L speed_err_min, speed_err_max;
  L torque_err_sum;     // sum of |Te_hat - Te|
  L flux_cross_sum, flux_dot_sum;  // psi_hat x psi and psi_hat . psi
  L psi_sq_sum, psi_hat_sq_sum;    // |psi|^2 and |psi_hat|^2
  L te_sum, te_sq_sum;  // electromagnetic torque (the plant's)
  L limit_steps;        // samples at the torque or voltage limit
  L diverged_at;        // time the lane was frozen (infinity: never)
};

enum class Outcome { converged, biased, oscillating, limit, diverged };
inline constexpr int kOutcomeCount = 5;
inline const char* outcome_name(Outcome o) {
  constexpr const char* names[] = {"converged", "biased", "oscillating", "limit", "diverged"};
  return names[int(o)];
}
inline bool is_unstable(Outcome o) {
  return o == Outcome::oscillating || o == Outcome::limit || o == Outcome::diverged;
}
// The unstable outcomes in two kinds: the drive lost (the estimate diverged
// or the drive sits at a limit) or oscillating (a ripple above the band).
inline bool is_lost(Outcome o) { return o == Outcome::limit || o == Outcome::diverged; }

struct OutcomeThresholds {
  double diverge_error = 1.0;    // estimation-error norm (p.u.) at which a lane is frozen
  double bias = 0.02;            // |mean speed error| above this is "biased"
  double flux_bias = 0.05;       // flux estimate off by more (relative magnitude, or angle in rad): "biased"
  double oscillation = 0.05;     // peak-to-peak speed error above this is "oscillating"
  double limit_fraction = 0.5;   // fraction of the window at a limit for "limit"
  double growth = 0.02;          // growth rate (1/p.u. time) above which a lane counts as diverging
  // An estimate is lost beyond these: the RMS error norm above `lost` with
  // the speed error reaching beyond it too (a wrong equilibrium, or a limit
  // cycle swinging that far), or the flux magnitude off by a factor beyond
  // 1 -+ flux_lost (collapsed or run away) or its angle by more than
  // flux_lost rad (the field orientation lost).
  double lost = 0.25;
  double flux_lost = 0.5;
};

// The per-lane result, in double whatever the lane precision.
struct LaneMetrics {
  Outcome outcome = Outcome::converged;
  double decided_at = 0;       // p.u. time the outcome was decided
  double speed_err_mean = 0;   // signed mean of omega_hat - omega
  double speed_err_max = 0;    // max |omega_hat - omega|
  double speed_err_pp = 0;     // peak-to-peak
  double growth_rate = 0;      // 1/p.u. time, from log of the error norm over two windows
  double torque_err_mean = 0;  // mean |Te_hat - Te|
  double flux_angle_err = 0;   // rad, angle from psi to psi_hat of the window's mean
  double flux_mag_err = 0;     // RMS |psi_hat| over RMS |psi|, minus 1
  double te_mean = 0, te_ripple = 0;  // mean and standard deviation of Te
  double limit_fraction = 0;
  double final_error = 0;      // RMS error norm over the second half-window
};

template <class L>
void reset(MetricAccum<L>& m) {
  const L zero = splat<L>(0.0);
  m = MetricAccum<L>{zero, zero, zero, zero, zero, splat<L>(std::numeric_limits<double>::infinity()),
                     splat<L>(-std::numeric_limits<double>::infinity()), zero, zero, zero, zero, zero, zero,
                     zero, zero, splat<L>(std::numeric_limits<double>::infinity())};
}

// Reads lane k of the accumulators; `half_span` is the p.u. time between the
// centres of the two half-windows, `end_time` the horizon.
template <class L>
LaneMetrics finish_lane(const MetricAccum<L>& m, int k, double half_span, double end_time,
                        const OutcomeThresholds& th) {
  auto g = [&](const L& x) { return double(lane_get(x, k)); };
  LaneMetrics r;
  const double n1 = g(m.n1), n2 = g(m.n2), n = n1 + n2;
  const double diverged_at = g(m.diverged_at);
  if (n > 0) {
    r.speed_err_mean = g(m.speed_err_sum) / n;
    r.speed_err_max = std::max(std::fabs(g(m.speed_err_min)), std::fabs(g(m.speed_err_max)));
    r.speed_err_pp = g(m.speed_err_max) - g(m.speed_err_min);
    r.torque_err_mean = g(m.torque_err_sum) / n;
    r.flux_angle_err = std::atan2(-g(m.flux_cross_sum), g(m.flux_dot_sum));
    const double psi_sq = g(m.psi_sq_sum);
    r.flux_mag_err = psi_sq > 0 ? std::sqrt(g(m.psi_hat_sq_sum) / psi_sq) - 1 : 0;
    r.te_mean = g(m.te_sum) / n;
    r.te_ripple = std::sqrt(std::max(0.0, g(m.te_sq_sum) / n - r.te_mean * r.te_mean));
    r.limit_fraction = g(m.limit_steps) / n;
  }
  if (n1 > 0 && n2 > 0) {
    const double ms1 = g(m.err_sq1) / n1, ms2 = g(m.err_sq2) / n2;
    r.final_error = std::sqrt(ms2);
    // Error norms below rounding carry no growth information.
    const double floor = 1e-24;
    r.growth_rate = 0.5 * std::log((ms2 + floor) / (ms1 + floor)) / half_span;
  }
  if (std::isfinite(diverged_at)) {
    r.outcome = Outcome::diverged;
    r.decided_at = diverged_at;
  } else if ((r.growth_rate > th.growth && r.final_error > th.bias) ||
             (r.final_error > th.lost && r.speed_err_max > th.lost) ||
             !(std::fabs(r.flux_mag_err) <= th.flux_lost) || !(std::fabs(r.flux_angle_err) <= th.flux_lost)) {
    // Growing past the bias band, or far from the machine: the speed far
    // off (settled there or swinging there), or the flux collapsed (a slow
    // drift), run away or turned away. A settled estimate whose flux is off
    // by less, with the speed held, is biased, not lost.
    r.outcome = Outcome::diverged;
    r.decided_at = end_time;
  } else if (r.limit_fraction > th.limit_fraction) {
    r.outcome = Outcome::limit;
    r.decided_at = end_time;
  } else if (r.speed_err_pp > th.oscillation) {
    r.outcome = Outcome::oscillating;
    r.decided_at = end_time;
  } else if (std::fabs(r.speed_err_mean) > th.bias || std::fabs(r.flux_mag_err) > th.flux_bias ||
             std::fabs(r.flux_angle_err) > th.flux_bias) {
    r.outcome = Outcome::biased;
    r.decided_at = end_time;
  } else {
    r.outcome = Outcome::converged;
    r.decided_at = end_time;
  }
  return r;
}

}  // namespace imr
