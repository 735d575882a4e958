// Full-order speed observers of the paper: the AFO (6)-(9) with stabilizing
// functions (19)-(20) and an adaptive speed law (21), (23) or (28)-(30), and
// the NAFO (48) whose speed is algebraic. The readings of the paper's signs
// are options here and are argued in kernels/README.md.
#pragma once

#include "kernels/machine.h"

namespace imr {

enum class ObserverKind { afo, nafo };
// Multiplier of k_c in front of s_omega.
enum class KfMode { constant, omega_hat, sign_ref, sign_hat, eq49, eq50 };
// Remark 4's low-pass filter: on s_omega, on the whole algebraic speed (NAFO), or none.
enum class FilterPlace { none, s_omega, speed };
enum class ObserverMethod { rk4, euler, exact_hold };
// What the speed law sees inside one sample: inputs held at the sample's start
// (as a DSP does), or re-evaluated at every RK stage.
enum class SpeedLawInputs { held, per_stage };
// How the observer gain is made, as a function of the speed the model uses
// (kernels/README.md, "Gain designs"): the paper's (19)-(20), none, or a
// design from the literature (the last two are reconstructions, see README).
enum class GainDesign { paper, zero, kubota, inverse_gamma, hinkkanen_luomi, sangwongwanich };

// The full-order observers' choices, uniform over a block (decoded from
// their keys by FullOrder::options, kernels/full_order.h).
struct FullOrderOptions {
  KfMode kf = KfMode::constant;
  FilterPlace filter = FilterPlace::none;
  ObserverMethod method = ObserverMethod::rk4;
  int hold_terms = 12;  // series terms of exact_hold
  SpeedLawInputs inputs = SpeedLawInputs::held;
  GainDesign gain = GainDesign::paper;
  // (44)/(48): omega_hat = nafo_sign * gamma * (...)/|psi_hat|^2. Printed: +1.
  // Working: -1 (the printed sign is positive feedback; see README).
  int nafo_sign = -1;
  // (49)/(50): printed k_f = +1 when the bracket is negative (sign -1 here);
  // the working reading takes k_f = sgn(bracket) (sign +1).
  int kf_rule_sign = 1;
  double sgn_zero = 1.0;        // value of sgn(0) for every sign rule
  // The AFO's speed law is PI (gamma_p != 0): the speed used is the
  // integrator plus -gamma_p a3 times (21)'s bracket (Kubota et al. 1993).
  bool pi_law = false;
};

template <class L>
struct ObserverGains {
  L gamma, gamma1;          // (21)/(23)
  L gamma_p;                // a proportional part on (21)'s bracket (Kubota's PI law); 0: none
  L c_alpha, c_psi, c_psi1; // (19)-(20)
  L k_c;                    // (28)/(48)
  L k_f_const;              // k_f in KfMode::constant
  L filter_bw;              // 1/T_i of Remark 4, rad per p.u. time
  L filter_alpha;           // the same filter discretized per sample: 1 - exp(-bw*Ts)
  L hysteresis;             // band around zero of the sign rules
  L pole_factor;            // GainDesign::kubota: observer poles = pole_factor x machine poles
  Vec2<L> lambda_s, lambda_r;  // GainDesign::inverse_gamma: (real, imaginary x sgn w^) of lambda_s, lambda_R
  L lambda0, omega_lambda;     // GainDesign::hinkkanen_luomi: lambda' = lambda0 below |w^| = omega_lambda, ~1/|w^| above
  L kappa;                     // GainDesign::sangwongwanich: lambda_s = -Rs + kappa (alpha + j w^)
};

template <class L>
struct ObserverState {
  Vec2<L> i, psi;
  L omega;      // AFO: integrator state; NAFO: the speed used (after filtering)
  L s_filt;     // filtered s_omega
  L omega_filt; // NAFO: filtered algebraic speed
  L k_f;        // held sign of the sign rules

  friend ObserverState operator+(const ObserverState& x, const ObserverState& y) {
    return {x.i + y.i, x.psi + y.psi, x.omega + y.omega, x.s_filt + y.s_filt,
            x.omega_filt + y.omega_filt, x.k_f + y.k_f};
  }
  friend ObserverState operator*(const L& s, const ObserverState& x) {
    return {s * x.i, s * x.psi, s * x.omega, s * x.s_filt, s * x.omega_filt, s * x.k_f};
  }
};

// Adaptation signals for a current error i_err = i_hat - i (13).
template <class L>
[[gnu::always_inline]] inline L cross_error(const Vec2<L>& i_err, const Vec2<L>& psi_hat) {
  return cross(i_err, psi_hat);  // i~a psi^b - i~b psi^a, the bracket of (21)
}
template <class L>
[[gnu::always_inline]] inline L s_omega(const Vec2<L>& i_err, const Vec2<L>& psi_hat) {
  return dot(i_err, psi_hat);  // (29)
}

template <class L>
[[gnu::always_inline]] inline L sign_with_zero(const L& x, double sgn_zero) {
  const L one = splat<L>(1.0);
  return select(x > splat<L>(0.0), one, select(x < splat<L>(0.0), -one, splat<L>(sgn_zero)));
}

// Sign rules with hysteresis: the sign changes only when the bracket leaves
// the band [-h, h]; inside it the held sign stays.
template <class L>
[[gnu::always_inline]] inline L sign_hysteresis(const L& x, const L& held, const L& h, double sgn_zero) {
  const L fresh = sign_with_zero(x, sgn_zero);
  const auto inside = lane_abs(x) <= h;
  return select(inside & (h > splat<L>(0.0)), held, fresh);
}

// (21), (23), (28): dw^/dtau = -gamma*a3*(i~ x psi^ + gamma1*w^ + k_c*k_f*s_omega),
// with `kc_term` = k_c*k_f*s_omega (zero for the classical law).
template <class L>
[[gnu::always_inline]] inline L afo_speed_law(const Coeffs<L>& c, const ObserverGains<L>& g, const L& ex,
                                              const L& omega_hat, const L& kc_term) {
  return -(g.gamma * c.a3) * (ex + g.gamma1 * omega_hat + kc_term);
}

// Stage right-hand side of (6)-(9) with (19)-(20); `omega` is the speed used
// in the model terms. Returns d/dtau of i_hat, psi_hat.
template <class L>
[[gnu::always_inline]] inline void observer_electrical_rhs(const Coeffs<L>& c, const ObserverGains<L>& g,
                                                          const Vec2<L>& i_hat, const Vec2<L>& psi_hat,
                                                          const L& omega, const Vec2<L>& u,
                                                          const Vec2<L>& i_meas, Vec2<L>& di,
                                                          Vec2<L>& dpsi) {
  const Vec2<L> e = i_hat - i_meas;
  di = c.a1 * i_hat + c.a2 * psi_hat - (c.a3 * omega) * j(psi_hat) + c.a4 * u - g.c_alpha * e;  // (6)-(7), (19)
  dpsi = c.a5 * psi_hat + omega * j(psi_hat) + c.a6 * i_hat - g.c_psi1 * e - (g.c_psi * omega) * j(e);  // (8)-(9), (20)
}

// A gain design as two complex numbers: the corrections are -k_i*e in
// di^/dtau and -k_psi*e in dpsi^/dtau (complex products, e = i^ - i). The
// paper's (19)-(20) is k_i = c_alpha, k_psi = c_psi1 + j c_psi w.
template <class L>
struct ComplexGain {
  Vec2<L> k_i, k_psi;
};

// `omega` is the speed in the model terms (the gains are scheduled on it).
// Formulas, sources and their conversion to this model: kernels/README.md.
template <class L>
[[gnu::always_inline]] inline ComplexGain<L> designed_gain(GainDesign d, const Coeffs<L>& c, const ObserverGains<L>& g,
                                                           const L& omega) {
  const L zero = splat<L>(0.0), one = splat<L>(1.0);
  switch (d) {
    case GainDesign::paper: return {{g.c_alpha, zero}, {g.c_psi1, g.c_psi * omega}};
    case GainDesign::zero: break;
    case GainDesign::kubota: {
      // Trace of the error matrix k x the machine's, determinant k^2 x its;
      // with a2 = -a3 a5 the determinant condition is linear in k_psi.
      const L km1 = g.pole_factor - one, k2m1 = g.pole_factor * g.pole_factor - one;
      const Vec2<L> gi{km1 * (c.a1 + c.a5), km1 * omega};
      const L inv_a3 = one / c.a3;
      return {-gi, Vec2<L>{inv_a3 * gi.a - k2m1 * (c.a6 + c.a1 * inv_a3), inv_a3 * gi.b}};
    }
    case GainDesign::inverse_gamma: {
      // Hinkkanen-Luomi's structure: gains lambda_s, lambda_R on (i - i^) in
      // the inverse-Gamma model's psi_s and psi_R equations, imaginary parts
      // odd in the speed. i^ = (psi_s - psi_R)/L'sigma, psi_R = (Lm/Lr) psi_r
      // give k_i = a4 (lambda_s - lambda_R), k_psi = (Lr/Lm) lambda_R.
      const L sg = select(omega < zero, -one, one);
      const Vec2<L> ls{g.lambda_s.a, g.lambda_s.b * sg}, lr{g.lambda_r.a, g.lambda_r.b * sg};
      return {c.a4 * (ls - lr), (one / c.lm_lr) * lr};
    }
    case GainDesign::hinkkanen_luomi: {
      // lambda_s = lambda' (1 + j sgn w^), lambda_R = lambda' (-1 + j sgn w^):
      // the imaginary parts cancel in k_i. One division: lambda'/(Lm/Lr).
      const L sg = select(omega < zero, -one, one);
      const L kpsi = (g.lambda0 * g.omega_lambda) / (c.lm_lr * lane_max(lane_abs(omega), g.omega_lambda));
      const L lp = kpsi * c.lm_lr;
      return {{(c.a4 + c.a4) * lp, zero}, {-kpsi, kpsi * sg}};
    }
    case GainDesign::sangwongwanich: {
      // a4 lambda_s with a4 Rs = -(a1 + a3 a6) and alpha = -a5; lambda_R = 0.
      const L ka = g.kappa * c.a4;
      return {{c.a1 + c.a3 * c.a6 - ka * c.a5, ka * omega}, {zero, zero}};
    }
  }
  return {{zero, zero}, {zero, zero}};
}

// (6)-(9) with a designed gain; the paper's keeps the function above (as complex products: 8 more flops a stage).
template <class L>
[[gnu::always_inline]] inline void observer_electrical_rhs(const Coeffs<L>& c, const ComplexGain<L>& k,
                                                          const Vec2<L>& i_hat, const Vec2<L>& psi_hat,
                                                          const L& omega, const Vec2<L>& u,
                                                          const Vec2<L>& i_meas, Vec2<L>& di,
                                                          Vec2<L>& dpsi) {
  const Vec2<L> e = i_hat - i_meas;
  di = c.a1 * i_hat + c.a2 * psi_hat - (c.a3 * omega) * j(psi_hat) + c.a4 * u - cmul(k.k_i, e);
  dpsi = c.a5 * psi_hat + omega * j(psi_hat) + c.a6 * i_hat - cmul(k.k_psi, e);
}
template <class L>
[[gnu::always_inline]] inline Complex2x2<L> observer_matrix(const Coeffs<L>& c, const ComplexGain<L>& k,
                                                            const L& omega) {
  const L zero = splat<L>(0.0);
  return {Vec2<L>{c.a1, zero} - k.k_i, {c.a2, -(c.a3 * omega)}, Vec2<L>{c.a6, zero} - k.k_psi, {c.a5, omega}};
}

// The same electrical observer as a linear complex system with omega frozen,
// for the exact-hold discretization.
template <class L>
[[gnu::always_inline]] inline Complex2x2<L> observer_matrix(const Coeffs<L>& c, const ObserverGains<L>& g,
                                                            const L& omega) {
  const L zero = splat<L>(0.0);
  return {{c.a1 - g.c_alpha, zero},
          {c.a2, -(c.a3 * omega)},
          {c.a6 - g.c_psi1, -(g.c_psi * omega)},
          {c.a5, omega}};
}

}  // namespace imr
