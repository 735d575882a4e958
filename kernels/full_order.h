// The paper's full-order observers as SpeedObservers: the AFO (6)-(9) with an
// adaptive speed law (21), (23) or (28)-(30), and the NAFO (48) whose speed
// is algebraic; their options (ObserverConfig in DriveConfig) and gains
// (ObserverGains, read from the study by engine/study.cpp) are the built-in
// ones, so `keys` is empty and the spec's gains are loaded as they are.
#pragma once

#include "kernels/observer.h"
#include "kernels/observer_concept.h"

namespace imr {

namespace detail {

template <class L>
[[gnu::always_inline]] inline L kf_multiplier(const ObserverConfig& cfg, const ObserverGains<L>& g,
                                              const L& omega_hat, const L& omega_ref, const L& k_f_rule) {
  switch (cfg.kf) {
    case KfMode::constant: return g.k_f_const;
    case KfMode::omega_hat: return omega_hat;  // (30)
    case KfMode::sign_ref: return sign_with_zero(omega_ref, cfg.sgn_zero);
    case KfMode::sign_hat: return sign_with_zero(omega_hat, cfg.sgn_zero);
    case KfMode::eq49:
    case KfMode::eq50: return k_f_rule;
  }
  return g.k_f_const;
}

// (44)/(48): the algebraic speed of the NAFO.
template <class L>
[[gnu::always_inline]] inline L nafo_speed(const ObserverConfig& cfg, const ObserverGains<L>& g,
                                           const L& ex, const L& kc_term, const Vec2<L>& psi_hat) {
  return splat<L>(double(cfg.nafo_sign)) * g.gamma * (ex + kc_term) / norm2(psi_hat);
}

}  // namespace detail

template <ObserverKind kKind>
struct FullOrder {
  template <class L>
  using State = ObserverState<L>;
  template <class L>
  using Params = ObserverGains<L>;
  static constexpr const char* name = kKind == ObserverKind::afo ? "afo" : "nafo";
  static constexpr ObserverKind kind = kKind;
  // The gains come from the spec (engine/study.cpp reads them), not from keys.
  static constexpr bool builtin = true;
  static constexpr std::array<ObserverKey, 0> keys{};

  static Params<double> params(const MachineParams<double>&, const double*, double) { return {}; }
  static State<double> start(const Coeffs<double>&, const Params<double>&, const Estimate<double>& g) {
    State<double> x{};
    x.i = g.i, x.psi = g.psi, x.omega = g.omega, x.omega_filt = g.omega, x.k_f = 1;
    return x;
  }

  // The speed-law inputs held over the sample: current error, (29), the sign
  // rules and the filters; the NAFO's speed (48).
  template <class L>
  [[gnu::always_inline]] static Estimate<L> sample(const DriveConfig& cfg, const Coeffs<L>& mc, const Params<L>& g,
                                                   State<L>& o, const ObserverInputs<L>& in) {
    const ObserverConfig& oc = cfg.observer;
    const Vec2<L> e0 = o.i - in.i_meas;
    const L ex0 = cross_error(e0, o.psi);
    const L s0 = s_omega(e0, o.psi);
    if (oc.kf == KfMode::eq49 || oc.kf == KfMode::eq50) {
      // (49): u_beta*i^_alpha - u_alpha*i^_beta = i^ x u with the applied voltage;
      // (50): the bracket of (44). Printed: k_f = +1 when negative.
      const L bracket = oc.kf == KfMode::eq49 ? cross(o.i, in.u_last_cmd) : ex0;
      o.k_f = sign_hysteresis(splat<L>(double(oc.kf_rule_sign)) * bracket, o.k_f, g.hysteresis, oc.sgn_zero);
    }
    const bool filt_s = oc.filter == FilterPlace::s_omega;
    if (filt_s && oc.inputs == SpeedLawInputs::held) o.s_filt = o.s_filt + g.filter_alpha * (s0 - o.s_filt);
    if constexpr (kKind == ObserverKind::nafo) {
      const L s_used0 = filt_s ? o.s_filt : s0;
      const L kc_term = g.k_c * detail::kf_multiplier(oc, g, o.omega, in.omega_ref, o.k_f) * s_used0;
      const L alg = detail::nafo_speed(oc, g, ex0, kc_term, o.psi);
      if (oc.filter == FilterPlace::speed) {
        o.omega_filt = o.omega_filt + g.filter_alpha * (alg - o.omega_filt);
        o.omega = o.omega_filt;
      } else {
        o.omega = alg;
      }
    }
    if constexpr (kKind == ObserverKind::afo) {
      if (oc.pi_law) {
        const L s_used0 = filt_s ? o.s_filt : s0;
        return {o.i, o.psi, pi_speed(oc, mc, g, o, ex0, in, s_used0), s0, o.s_filt};
      }
    }
    return {o.i, o.psi, o.omega, s0, o.s_filt};
  }

  // Stage right-hand side. The gain design is checked in every stage: two
  // RK4 paths (one per design family) chosen once per sample were slower
  // at x16 than this branch, which the predictor always gets right.
  template <class L>
  [[gnu::always_inline]] static State<L> rhs(const DriveConfig& cfg, const Coeffs<L>& mc, const Params<L>& g,
                                             const State<L>& y, const ObserverInputs<L>& in, const Estimate<L>& e0) {
    const ObserverConfig& oc = cfg.observer;
    const L zero = splat<L>(0.0);
    const bool filt_s = oc.filter == FilterPlace::s_omega;
    const bool held = oc.inputs == SpeedLawInputs::held;
    // Built field by field: a zero-initialised aggregate becomes a memset call.
    State<L> d;
    d.omega = zero;
    d.s_filt = zero;
    d.omega_filt = zero;
    // error_held: the stage sees e[k] = i^[k] - i[k] whatever i^ does.
    const bool e_held = cfg.observer_current == ObserverCurrent::error_held;
    const Vec2<L> e = e_held ? e0.i - in.i_meas : y.i - in.i_meas;
    const Vec2<L> i_meas = e_held ? y.i - e : in.i_meas;
    const L s_now = s_omega(e, y.psi);
    L om = y.omega;
    L s_used = filt_s ? e0.s_filt : e0.s_omega;
    if (!held) s_used = filt_s ? y.s_filt : s_now;
    if constexpr (kKind == ObserverKind::afo) {
      if (oc.pi_law) om = pi_speed(oc, mc, g, y, cross_error(e, y.psi), in, s_used);
    }
    if constexpr (kKind == ObserverKind::nafo) {
      if (!held) {
        const L kc_term = g.k_c * detail::kf_multiplier(oc, g, y.omega_filt, in.omega_ref, y.k_f) * s_used;
        const L alg = detail::nafo_speed(oc, g, cross_error(e, y.psi), kc_term, y.psi);
        om = oc.filter == FilterPlace::speed ? y.omega_filt : alg;
        d.omega_filt = g.filter_bw * (alg - y.omega_filt);
      }
    }
    if (oc.gain == GainDesign::paper)
      observer_electrical_rhs(mc, g, y.i, y.psi, om, in.u, i_meas, d.i, d.psi);
    else
      observer_electrical_rhs(mc, designed_gain(oc.gain, mc, g, om), y.i, y.psi, om, in.u, i_meas, d.i, d.psi);
    if constexpr (kKind == ObserverKind::afo) d.omega = speed_law(oc, mc, g, y, e, in, om, s_used);
    if (!held && filt_s) d.s_filt = g.filter_bw * (s_now - y.s_filt);
    d.k_f = zero;
    return d;
  }

  template <class L>
  [[gnu::always_inline]] static State<L> advance(const DriveConfig& cfg, const Coeffs<L>& mc, const Params<L>& g,
                                                 const State<L>& o, const ObserverInputs<L>& in, const Estimate<L>& e0) {
    const ObserverConfig& oc = cfg.observer;
    const L zero = splat<L>(0.0);
    const bool paper = oc.gain == GainDesign::paper;
    State<L> on = o;
    switch (oc.method) {
      case ObserverMethod::rk4:
        if (cfg.observer_current == ObserverCurrent::interpolated)
          on = rk4_step<L>(o, in.h, [&](const L& tau, const State<L>& y) { return rhs<L>(cfg, mc, g, y, in.at(tau), e0); });
        else
          on = rk4_step<L>(o, in.h, [&](const L&, const State<L>& y) { return rhs<L>(cfg, mc, g, y, in, e0); });
        break;
      case ObserverMethod::euler:
        on = o + in.h * rhs<L>(cfg, mc, g, o, in, e0);
        break;
      case ObserverMethod::exact_hold: {
        // Electrical part exact with omega frozen; the adaptation integrator by
        // forward Euler from the sample's start, as on a DSP.
        const L& omega_hat = e0.omega;
        if (paper) {
          const Complex2x2<L> mm = observer_matrix(mc, g, omega_hat);
          const Vec2<L> b1 = mc.a4 * in.u + g.c_alpha * in.i_meas;
          const Vec2<L> b2 = g.c_psi1 * in.i_meas + (g.c_psi * omega_hat) * j(in.i_meas);
          linear_hold_step(mm, b1, b2, on.i, on.psi, in.h, cfg.hold_terms);
        } else {
          const ComplexGain<L> kg = designed_gain(oc.gain, mc, g, omega_hat);
          linear_hold_step(observer_matrix(mc, kg, omega_hat), mc.a4 * in.u + cmul(kg.k_i, in.i_meas),
                           cmul(kg.k_psi, in.i_meas), on.i, on.psi, in.h, cfg.hold_terms);
        }
        if constexpr (kKind == ObserverKind::afo) {
          const L s_used0 = oc.filter == FilterPlace::s_omega ? e0.s_filt : e0.s_omega;
          on.omega = o.omega + in.h * speed_law(oc, mc, g, o, o.i - in.i_meas, in, o.omega, s_used0);
        }
        break;
      }
    }
    if constexpr (kKind == ObserverKind::nafo) {
      if (oc.inputs == SpeedLawInputs::held) on.omega = o.omega;  // recomputed from the state at the next sample
    }
    (void)zero;
    return on;
  }

  // The freeze of a diverged lane, field by field: the generic element loop
  // (select_all) kept the state in memory, which was slower at x16.
  template <class L>
  [[gnu::always_inline]] static State<L> select(const mask_t<L>& m, const State<L>& a, const State<L>& b) {
    return {imr::select(m, a.i, b.i),         imr::select(m, a.psi, b.psi),
            imr::select(m, a.omega, b.omega), imr::select(m, a.s_filt, b.s_filt),
            imr::select(m, a.omega_filt, b.omega_filt), imr::select(m, a.k_f, b.k_f)};
  }

  // Held (not states): the sign k_f of the sign rules (piecewise constant),
  // the NAFO's speed when it is algebraic (recomputed from i^, psi^ at every
  // sample).
  static int layout(const DriveConfig& cfg, StateElem* out) {
    using S = State<double>;
    const ObserverConfig& oc = cfg.observer;
    int n = 0;
    out[n++] = {IMR_ELEM(S, i.a), ElemKind::pair};
    out[n++] = {IMR_ELEM(S, psi.a), ElemKind::pair, true};
    if (kKind == ObserverKind::afo)
      out[n++] = {IMR_ELEM(S, omega), ElemKind::scalar};
    else if (oc.filter == FilterPlace::speed)
      out[n++] = {IMR_ELEM(S, omega_filt), ElemKind::scalar};
    else if (oc.kf == KfMode::omega_hat)
      out[n++] = {IMR_ELEM(S, omega), ElemKind::scalar};  // k_f reads the previous sample's speed
    if (oc.filter == FilterPlace::s_omega) out[n++] = {IMR_ELEM(S, s_filt), ElemKind::scalar};
    return n;
  }

 private:
  // Kubota's PI law: the speed the model and the controller use is the
  // integrator plus the proportional part on the same bracket (k_f from the
  // integrator's speed where it is omega_hat, to keep the law explicit).
  template <class L>
  [[gnu::always_inline]] static L pi_speed(const ObserverConfig& oc, const Coeffs<L>& mc, const Params<L>& g,
                                           const State<L>& y, const L& ex, const ObserverInputs<L>& in,
                                           const L& s_used) {
    const L kc_term = g.k_c * detail::kf_multiplier(oc, g, y.omega, in.omega_ref, y.k_f) * s_used;
    return y.omega - (g.gamma_p * mc.a3) * (ex + kc_term);
  }
  template <class L>
  [[gnu::always_inline]] static L speed_law(const ObserverConfig& oc, const Coeffs<L>& mc, const Params<L>& g,
                                            const State<L>& y, const Vec2<L>& e, const ObserverInputs<L>& in,
                                            const L& om, const L& s_used) {
    const L kc_term = g.k_c * detail::kf_multiplier(oc, g, om, in.omega_ref, y.k_f) * s_used;
    return afo_speed_law(mc, g, cross_error(e, y.psi), om, kc_term);
  }
};

using FullOrderAfo = FullOrder<ObserverKind::afo>;
using FullOrderNafo = FullOrder<ObserverKind::nafo>;

}  // namespace imr
