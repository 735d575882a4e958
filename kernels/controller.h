// Multiscalar control (Krzeminski), MODEL.md: four discrete PI controllers in
// cascade and the decoupling that makes x12 and x22 first-order with 1/Tv.
#pragma once

#include "kernels/machine.h"

namespace imr {

// The drive's torque limit (p.u.) in the paper's setup and this project's
// default (studies: control.torque_limit).
inline constexpr double kPaperTorqueLimit = 0.9;

enum class ControlMode { speed, dynamometer };

template <class L>
struct PiGains {
  L kp, ki, limit;  // ki is per sample (Table II read as a discrete gain)
};

template <class L>
struct ControllerParams {
  PiGains<L> speed, x12, flux, x22;  // x11, x12, x21, x22 loops of Table II
  L x21_ref;                         // |psi|^2 reference
  L u_max;                           // stator voltage circle
  L delay;                           // 0: u[k] applied in period k; 1: in period k+1
};

// Discrete PI with conditional integration (clamping) as anti-windup: the
// integrator does not move while the output is saturated and the error
// drives it further into saturation. The integrator is also kept inside the
// limit, so a saturated loop recovers within one sample of the error turning.
template <class L>
[[gnu::always_inline]] inline L pi_step(const PiGains<L>& g, L& integ, const L& err, mask_t<L>& saturated) {
  const L zero = splat<L>(0.0);
  const L y = g.kp * err + integ;
  const auto hi = y > g.limit, lo = y < -g.limit;
  const auto push = (hi & (err > zero)) | (lo & (err < zero));
  const L next = select(push, integ, integ + g.ki * err);
  integ = lane_max(-g.limit, lane_min(g.limit, next));
  saturated = hi | lo;
  return lane_max(-g.limit, lane_min(g.limit, y));
}

template <class L>
struct ControllerState {
  L i_speed, i_x12, i_flux, i_x22;  // PI integrators
  Vec2<L> u_prev;                   // command of the previous sample (delay = 1)
};

// One sample of the controller from the feedback (omega, psi, i) it is given
// and the drive's model coefficients. `ref` is the speed reference (speed
// mode) or the torque reference (dynamometer mode).
template <class L, ControlMode kMode>
[[gnu::always_inline]] inline Vec2<L> multiscalar_control(const Coeffs<L>& c, const ControllerParams<L>& p,
                                                          ControllerState<L>& s, const L& omega,
                                                          const Vec2<L>& psi, const Vec2<L>& i,
                                                          const L& ref, mask_t<L>& at_limit) {
  const L x11 = omega;
  const L x12 = cross(psi, i);
  const L x21 = norm2(psi);
  const L x22 = dot(psi, i);
  mask_t<L> sat_speed, sat_x12, sat_flux, sat_x22;
  L x12_ref;
  if constexpr (kMode == ControlMode::speed) {
    x12_ref = pi_step(p.speed, s.i_speed, ref - x11, sat_speed);
  } else {
    // The torque reference enters as x12* = T*/(Lm/Lr), inside the torque limit.
    x12_ref = lane_max(-p.speed.limit, lane_min(p.speed.limit, ref / c.lm_lr));
    sat_speed = lane_abs(ref / c.lm_lr) > p.speed.limit;
  }
  const L m1 = pi_step(p.x12, s.i_x12, x12_ref - x12, sat_x12);
  const L x22_ref = pi_step(p.flux, s.i_flux, p.x21_ref - x21, sat_flux);
  const L m2 = pi_step(p.x22, s.i_x22, x22_ref - x22, sat_x22);

  // Decoupling; |i|^2 = (x12^2 + x22^2)/x21 keeps it in multiscalar variables.
  const L inv_tv = -(c.a1 + c.a5);
  const L inv_a4 = splat<L>(1.0) / c.a4;
  const L i_sq = (x12 * x12 + x22 * x22) / x21;
  const L u1 = (x11 * (x22 + c.a3 * x21) + m1 * inv_tv) * inv_a4;
  const L u2 = (-(x11 * x12) - c.a2 * x21 - c.a6 * i_sq + m2 * inv_tv) * inv_a4;
  Vec2<L> u = (splat<L>(1.0) / x21) * (u2 * psi + u1 * j(psi));

  // Voltage circle: scale down, keep the angle.
  const L mag2 = norm2(u);
  const auto over = mag2 > p.u_max * p.u_max;
  const L scale = select(over, p.u_max / lane_sqrt(select(over, mag2, splat<L>(1.0))), splat<L>(1.0));
  u = scale * u;
  at_limit = sat_speed | over;
  return u;
}

}  // namespace imr
