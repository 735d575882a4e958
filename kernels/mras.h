// The rotor-flux MRAS of Schauder, "Adaptive speed identification for vector
// control of induction motors without rotational transducers", IEEE Trans.
// Ind. Appl. 28(5), 1992 (the paper's ref. [17]): the voltage model is the
// reference, the current model run at the estimated speed is the adjustable
// model, and a PI law drives the cross product of their fluxes to zero. As in
// Schauder's scheme the voltage model's pure integrator is a low-pass
// 1/(s + omega_c), and the same high-pass s/(s + omega_c) filters the current
// model's flux before the comparison, so both fluxes see one filter.
// kernels/README.md ("Adding an observer") walks through this header.
#pragma once

#include <array>

#include "kernels/observer_concept.h"

namespace imr {

struct MrasObserver {
  static constexpr const char* name = "mras";
  static constexpr std::array<ObserverKey, 3> keys{{
      {"omega_c", 0.02, 0.0, 1.0, "corner of the low-pass and high-pass filters, rad per p.u. time (0.02: 1 Hz)"},
      {"kp", 0.4, 0.0, 100.0, "proportional gain of the speed law (p.u. speed per unit flux cross product)"},
      {"ki", 0.04, 0.0, 100.0, "integral gain of the speed law, per p.u. time"},
  }};

  using Options = NoOptions;
  static Options options(const double*) { return {}; }

  template <class L>
  struct Params {
    L k_v;  // Lr/Lm: stator-side voltages to d psi_r/dtau
    L c_l;  // (Lr/Lm) L_sigma = 1/a3: the leakage flux per unit current, in psi_r units
    L rs, omega_c, kp, ki;
  };

  // psi_v = w - c_l i is the reference model's (filtered) flux: carrying
  // w = psi_v + c_l i integrates the leakage term without differentiating
  // the measured current. psi: the adjustable model; y: psi high-passed;
  // xi: the speed law's integrator.
  template <class L>
  struct State {
    Vec2<L> w, psi, y;
    L xi;

    friend State operator+(const State& a, const State& b) { return {a.w + b.w, a.psi + b.psi, a.y + b.y, a.xi + b.xi}; }
    friend State operator*(const L& s, const State& a) { return {s * a.w, s * a.psi, s * a.y, s * a.xi}; }
  };

  static Params<double> params(const MachineParams<double>& m, const double* v, double) {
    return {m.Lr / m.Lm, (m.Ls * m.Lr - m.Lm * m.Lm) / m.Lm, m.Rs, v[0], v[1], v[2]};
  }

  // Both filtered fluxes start in the steady state of the guessed operating
  // point: psi j w_s/(j w_s + omega_c), w_s = omega + slip.
  static State<double> start(const Coeffs<double>& mc, const Params<double>& p, const Estimate<double>& g) {
    const double ws = g.omega + mc.a6 * cross(g.psi, g.i) / norm2(g.psi), wc = p.omega_c;
    const double n = ws * ws + wc * wc;
    const Vec2<double> gain = n > 0 ? Vec2<double>{ws * ws / n, ws * wc / n} : Vec2<double>{1, 0};
    const Vec2<double> psi_f = cmul(gain, g.psi);
    return {psi_f + p.c_l * g.i, g.psi, psi_f, g.omega};
  }

  // Error y x psi_v = Im(psi_v conj(y)): positive when the reference flux
  // leads, i.e. when the adjustable model runs too slow.
  template <class L>
  [[gnu::always_inline]] static L error(const Params<L>& p, const State<L>& x, const Vec2<L>& i) {
    return cross(x.y, x.w - p.c_l * i);
  }

  template <class L>
  static Estimate<L> sample(const DriveConfig&, const Options&, const Coeffs<L>&, const Params<L>& p, State<L>& x,
                            const ObserverInputs<L>& in) {
    const L eps = error(p, x, in.i_meas);
    return {in.i_meas, x.psi, p.kp * eps + x.xi, eps, splat<L>(0.0)};  // no current estimate: the measured one
  }

  template <class L>
  static State<L> rhs(const DriveConfig&, const Options&, const Coeffs<L>& mc, const Params<L>& p, const State<L>& y,
                      const ObserverInputs<L>& in, const Estimate<L>&) {
    const Vec2<L> i = in.i_meas;
    const L eps = error(p, y, i);
    const L omega = p.kp * eps + y.xi;                               // PI speed law
    const Vec2<L> f = mc.a6 * i + mc.a5 * y.psi + omega * j(y.psi);  // current model (2)
    State<L> d;
    d.w = p.k_v * (in.u - p.rs * i) - p.omega_c * (y.w - p.c_l * i);  // voltage model, low-passed
    d.psi = f;
    d.y = f - p.omega_c * y.y;  // s/(s + omega_c) of psi
    d.xi = p.ki * eps;
    return d;
  }

  static int layout(const DriveConfig&, const Options&, StateElem* out) {
    out[0] = {IMR_ELEM(State<double>, w), ElemKind::pair, false};
    out[1] = {IMR_ELEM(State<double>, psi), ElemKind::pair, true};
    out[2] = {IMR_ELEM(State<double>, y), ElemKind::pair, false};
    out[3] = {IMR_ELEM(State<double>, xi), ElemKind::scalar, false};
    return 4;
  }
};

}  // namespace imr
