// The reduced-order flux observer with speed adaptation of Hinkkanen,
// Harnefors and Luomi (IEEE Trans. Power Electron. 25(5), 2010), with a
// stator-resistance adaptation, written in the stationary frame and in this
// project's (i, psi_r) model. Equations, the conversion from the authors'
// inverse-Gamma model, the discretization and what is ours rather than
// theirs: kernels/README.md, "Reduced-order observer".
#pragma once

#include <array>

#include "kernels/observer_concept.h"

namespace imr {

// Two registered observers share this code: without the resistance
// adaptation Rs is a constant, not a state of the sampled system (listing it
// would put an eigenvalue at 1 into every linearization), so the adaptive
// one is its own observer with its own key.
template <bool kAdaptRs>
struct ReducedOrder {
  static constexpr const char* name = kAdaptRs ? "reduced_order_rs" : "reduced_order";
  static constexpr ObserverKey kCommon[3] = {
      {"lambda0", 0.5, 0.0, 10.0, "flux-error decay rate at zero speed, in units of R_R/L_M (authors' default 0.5)"},
      {"zeta", 0.2, 0.0, 5.0, "speed-proportional part of the decay rate (authors' default 0.2)"},
      {"alpha_o", 0.8, 0.0, 10.0, "speed-adaptation bandwidth, rad per p.u. time (0.8 = 2 pi 40 rad/s at 50 Hz)"},
  };
  static constexpr auto keys = [] {
    std::array<ObserverKey, kAdaptRs ? 4 : 3> k{kCommon[0], kCommon[1], kCommon[2]};
    if constexpr (kAdaptRs) k[3] = {"k_rs", 0.3, 0.0, 100.0, "stator-resistance adaptation gain (README: above about 0.3 regeneration at rated load oscillates)"};
    return k;
  }();

  using Options = NoOptions;
  static Options options(const double*) { return {}; }

  template <class L>
  struct Params {
    L k_v;      // Lr/Lm: stator-side voltages to d psi_r/dtau
    L c_l;      // (Lr/Lm) L_sigma = 1/a3: the leakage flux per unit current, in psi_r units
    L alpha;    // R_R/L_M = Rr/Lr
    L lam0, zeta, alpha_o, k_rs;
    L rs0;      // the model's Rs, where the adaptation starts
    L h, inv_h; // the sample period and its inverse
  };

  // w = psi_r^ + c_l i: the voltage model integrates u - Rs i into w over
  // the sample, so its leakage term needs no differentiated current. `i_prev`
  // and `u_prev` are i[k-1] and the voltage applied over the last sample
  // (kept here, not read from the drive: it is what the observer was given,
  // whatever the controller's delay). Held over the sample, set by sample():
  // `v`, the voltage model's d psi_r/dtau at the sample instant (for the
  // error), and `i_avg`, the current's mean over the coming sample (for the
  // Rs i of the integral).
  template <class L>
  struct State {
    Vec2<L> w;
    L omega, rs;
    Vec2<L> i_prev, u_prev, v, i_avg;

    friend State operator+(const State& a, const State& b) {
      return {a.w + b.w,           a.omega + b.omega, a.rs + b.rs,      a.i_prev + b.i_prev,
              a.u_prev + b.u_prev, a.v + b.v,         a.i_avg + b.i_avg};
    }
    friend State operator*(const L& s, const State& a) {
      return {s * a.w, s * a.omega, s * a.rs, s * a.i_prev, s * a.u_prev, s * a.v, s * a.i_avg};
    }
  };

  static Params<double> params(const MachineParams<double>& m, const double* v, double Ts) {
    const double lm_lr = m.Lm / m.Lr, alpha = m.Rr / m.Lr;
    return {1.0 / lm_lr, (m.Ls * m.Lr - m.Lm * m.Lm) / m.Lm, alpha, v[0] * alpha, v[1], v[2],
            kAdaptRs ? v[3] : 0.0, m.Rs, Ts, 1.0 / Ts};
  }

  // e^{j a} for small |a| without libm: the Cayley transform (1 + j a/2)/(1 - j a/2),
  // unit modulus, phase error a^3/12.
  template <class L>
  [[gnu::always_inline]] static Vec2<L> small_rotation(const L& a) {
    const L q = splat<L>(0.25) * a * a;
    const L inv = splat<L>(1.0) / (splat<L>(1.0) + q);
    return {(splat<L>(1.0) - q) * inv, a * inv};
  }

  template <class L>
  [[gnu::always_inline]] static L stator_frequency(const Coeffs<L>& mc, const Vec2<L>& psi, const Vec2<L>& i,
                                                   const L& omega) {
    return omega + mc.a6 * cross(psi, i) / norm2(psi);  // omega + slip of the current model
  }

  // The past sample as on the guessed operating point's steady state: i[k-1]
  // one sample back, the voltage Rs i + j w_s (Lm/Lr) w half a sample back.
  static State<double> start(const Coeffs<double>& mc, const Params<double>& p, const Estimate<double>& g) {
    const double ws = stator_frequency(mc, g.psi, g.i, g.omega);
    const Vec2<double> w = g.psi + p.c_l * g.i;
    const Vec2<double> u = p.rs0 * g.i + (ws / p.k_v) * j(w);
    return {w, g.omega, p.rs0, cmul(small_rotation(-ws * p.h), g.i), cmul(small_rotation(-0.5 * ws * p.h), u),
            {0, 0}, g.i};
  }

  // The back-EMF error (v^ - v) conj(psi^)/|psi^|^2: its real part drives the
  // flux correction, its imaginary part the speed.
  template <class L>
  [[gnu::always_inline]] static Vec2<L> emf_error(const Coeffs<L>& mc, const Vec2<L>& psi, const Vec2<L>& i,
                                                  const L& omega, const Vec2<L>& v) {
    const Vec2<L> v_hat = mc.a6 * i + mc.a5 * psi + omega * j(psi);  // current model (2)
    const Vec2<L> d = v_hat - v;
    const L inv = splat<L>(1.0) / norm2(psi);
    return {dot(d, psi) * inv, cross(psi, d) * inv};
  }

  template <class L>
  static Estimate<L> sample(const DriveConfig&, const Options&, const Coeffs<L>& mc, const Params<L>& p, State<L>& x,
                            const ObserverInputs<L>& in) {
    const Vec2<L> i = in.i_meas;
    const Vec2<L> psi = x.w - p.c_l * i;
    // The previous sample's voltage and current difference give the voltage
    // model at k - 1/2; a half-sample rotation at the estimated stator
    // frequency moves it to k, and i[k] to the middle of the coming sample
    // (both exact in a steady state, to (omega_s Ts)^2/24).
    const Vec2<L> half = small_rotation(splat<L>(0.5) * p.h * stator_frequency(mc, psi, i, x.omega));
    const Vec2<L> i_mid = splat<L>(0.5) * (i + x.i_prev);
    const Vec2<L> v_mid = p.k_v * (x.u_prev - x.rs * i_mid) - (p.c_l * p.inv_h) * (i - x.i_prev);
    x.v = cmul(half, v_mid);
    x.i_avg = cmul(half, i);
    x.i_prev = i;
    const Vec2<L> eps = emf_error(mc, psi, i, x.omega, x.v);
    return {i, psi, x.omega, eps.b, eps.a};
  }

  template <class L>
  static State<L> rhs(const DriveConfig&, const Options&, const Coeffs<L>& mc, const Params<L>& p, const State<L>& y,
                      const ObserverInputs<L>& in, const Estimate<L>&) {
    const Vec2<L> i = in.i_meas;
    const Vec2<L> psi = y.w - p.c_l * i;
    const Vec2<L> eps = emf_error(mc, psi, i, y.omega, y.v);
    // k = (lambda0 alpha + zeta |w^|)/(alpha - j w^), applied with k1 = k2:
    // k e + k conj_f(e) = 2 k psi^ Re(eps) for e = v^ - v.
    const L wa = y.omega;
    const L num = p.lam0 + p.zeta * lane_abs(wa);
    const L den = num / (p.alpha * p.alpha + wa * wa);
    const Vec2<L> k{den * p.alpha, den * wa};
    const L two_re = splat<L>(2.0) * eps.a;
    State<L> d;
    d.w = p.k_v * (in.u - y.rs * y.i_avg) + two_re * cmul(k, psi);
    d.omega = p.alpha_o * (two_re * k.b - eps.b);
    // Ours (README): the sign of d Re(eps)/d Rs is that of omega_s * torque.
    d.rs = splat<L>(0.0);
    if constexpr (kAdaptRs) d.rs = -(p.k_rs * stator_frequency(mc, psi, i, y.omega) * cross(psi, i)) * eps.a;
    d.i_prev = {splat<L>(0.0), splat<L>(0.0)};
    d.u_prev = d.v = d.i_avg = d.i_prev;
    return d;
  }

  // Forward Euler, as the authors discretize: the voltage model's forcing is
  // constant over the sample, so its integral is exact; the corrections and
  // the adaptation laws take the error at the sample instant, where v, psi^
  // and i are consistent (RK4 stages would rotate psi^ against the held v
  // and bias the equilibrium by about omega_s Ts of the back-EMF).
  template <class L>
  static State<L> advance(const DriveConfig& cfg, const Options& o, const Coeffs<L>& mc, const Params<L>& p, const State<L>& x,
                          const ObserverInputs<L>& in, const Estimate<L>& e) {
    State<L> n = x + p.h * rhs(cfg, o, mc, p, x, in, e);
    n.u_prev = in.u;
    return n;
  }

  static int layout(const DriveConfig&, const Options&, StateElem* out) {
    out[0] = {IMR_ELEM(State<double>, w), ElemKind::pair, true};
    out[1] = {IMR_ELEM(State<double>, omega), ElemKind::scalar, false};
    out[2] = {IMR_ELEM(State<double>, i_prev), ElemKind::pair, false};
    out[3] = {IMR_ELEM(State<double>, u_prev), ElemKind::pair, false};
    if constexpr (kAdaptRs) out[4] = {IMR_ELEM(State<double>, rs), ElemKind::scalar, false};
    return kAdaptRs ? 5 : 4;
  }
};

using ReducedOrderObserver = ReducedOrder<false>;
using ReducedOrderRsObserver = ReducedOrder<true>;

}  // namespace imr
