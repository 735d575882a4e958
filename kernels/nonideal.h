// What stands between the controller and the machine: the inverter's voltage
// errors and the current sensors. Every magnitude is a per-lane parameter so
// Monte Carlo can randomize it; all zero gives the ideal drive.
#pragma once

#include "kernels/rng.h"
#include "kernels/vec2.h"

namespace imr {

template <class L>
struct InverterParams {
  L dead_voltage;   // p.u. dead-time voltage error per phase before compensation (t_d*f_sw*Udc)
  L compensation;   // fraction of the dead-time error compensated (residual = 1 - this)
  L threshold;      // p.u. device threshold voltage
  L r_on;           // p.u. device on-resistance
  L i_linear;       // p.u. phase current below which the error is linear in the current
  L dc_gain_error;  // measured/true DC-link voltage - 1: applied = commanded / (1 + this)
};

template <class L>
struct SensorParams {
  L offset_a, offset_b;  // p.u.
  L gain_a, gain_b;      // relative gain errors
  L noise;               // p.u. standard deviation per sample, per phase
  L quantum;             // p.u. ADC step (0: none)
};

inline constexpr double kSqrt3 = 1.7320508075688772;

template <class L>
struct Phases {
  L a, b, c;
};

template <class L>
[[gnu::always_inline]] inline Phases<L> to_phases(const Vec2<L>& x) {
  const L half = splat<L>(0.5), r3h = splat<L>(0.5 * kSqrt3);
  return {x.a, -half * x.a + r3h * x.b, -half * x.a - r3h * x.b};
}
template <class L>
[[gnu::always_inline]] inline Vec2<L> from_phases(const Phases<L>& p) {
  const L two_thirds = splat<L>(2.0 / 3.0), half = splat<L>(0.5), inv_r3 = splat<L>(1.0 / kSqrt3);
  return {two_thirds * (p.a - half * p.b - half * p.c), inv_r3 * (p.b - p.c)};
}

// Voltage the machine receives for a commanded voltage: per phase, the dead
// time and threshold oppose the phase current (saturating sign with a linear
// zone), the on-resistance drops i*r_on; the DC-link gain error scales all.
template <class L>
[[gnu::always_inline]] inline Vec2<L> inverter_output(const InverterParams<L>& p, const Vec2<L>& u_cmd,
                                                      const Vec2<L>& i) {
  const Phases<L> ip = to_phases(i);
  const L one = splat<L>(1.0);
  const L inv_lin = one / p.i_linear;
  const L drop = p.dead_voltage * (one - p.compensation) + p.threshold;
  auto phase_error = [&](const L& x) {
    const L s = lane_max(splat<L>(-1.0), lane_min(one, x * inv_lin));
    return -(drop * s) - p.r_on * x;
  };
  const Vec2<L> du = from_phases(Phases<L>{phase_error(ip.a), phase_error(ip.b), phase_error(ip.c)});
  return (one / (one + p.dc_gain_error)) * u_cmd + du;
}

// Two phase sensors (a, b), then Clarke with i_c = -i_a - i_b. The errors
// are added to the true (alpha, beta) current rather than rebuilt from the
// phases, so ideal sensors return the current bit for bit (which the
// mirror-symmetry test relies on). Noise: channels 0 and 1 of the lane's
// stream at this step.
template <class L, bool kNoise>
[[gnu::always_inline]] inline Vec2<L> measure_current(const SensorParams<L>& p, const Vec2<L>& i,
                                                      const u64_t<L>& key, std::uint64_t step) {
  const Phases<L> ph = to_phases(i);
  L da = p.gain_a * ph.a + p.offset_a;
  L db = p.gain_b * ph.b + p.offset_b;
  if constexpr (kNoise) {
    da = da + p.noise * unit_noise<L>(key, step, 0);
    db = db + p.noise * unit_noise<L>(key, step, 1);
  }
  const L inv_r3 = splat<L>(1.0 / kSqrt3), two = splat<L>(2.0), one = splat<L>(1.0);
  const Vec2<L> exact{i.a + da, i.b + (da + two * db) * inv_r3};
  // ADC quantization acts on the phase readings.
  const auto quantized = p.quantum > splat<L>(0.0);
  const L q = select(quantized, p.quantum, one);
  const L qa = q * round_nearest((ph.a + da) / q);
  const L qb = q * round_nearest((ph.b + db) / q);
  return select(quantized, Vec2<L>{qa, (qa + two * qb) * inv_r3}, exact);
}

}  // namespace imr
