// A toy observer registered from the test tree (kernels/observers.h,
// IMROBUST_EXTRA_OBSERVERS_HEADER): the stator voltage model with a low-pass
// in place of its integrator, and the speed as the rotation rate of its flux
// minus the slip, low-passed. The low-pass turns and shrinks the flux (by
// j w_s/(j w_s + omega_c)), so the slip and the speed carry a steady-state
// error that grows as w_s falls (toy_check.py computes it). It is written against kernels/observer_concept.h
// only; the build in this folder runs it through `imrobust run`,
// `imrobust linearize` and the kernel benchmark without a line of engine/.
#pragma once

#include <array>

#include "kernels/observer_concept.h"

namespace imr {

struct ToyVoltageModel {
  static constexpr const char* name = "toy_voltage_model";
  static constexpr std::array<ObserverKey, 2> keys{{
      {"omega_c", 0.02, 0.0, 1.0, "corner of the voltage model's low-pass, rad per p.u. time"},
      {"k_w", 2.0, 0.0, 100.0, "bandwidth of the speed estimate's low-pass, rad per p.u. time"},
  }};
  using Options = NoOptions;
  static Options options(const double*) { return {}; }

  template <class L>
  struct Params {
    L k_v;  // Lr/Lm: stator-side voltages to d psi_r/dtau
    L c_l;  // (Lr/Lm) L_sigma: the leakage flux per unit current, in psi_r units
    L rs, omega_c, k_w;
  };
  // w = psi_r^ + c_l i (the voltage model integrates into w, so the leakage
  // term needs no differentiated current); omega: the speed estimate.
  template <class L>
  struct State {
    Vec2<L> w;
    L omega;
    friend State operator+(const State& a, const State& b) { return {a.w + b.w, a.omega + b.omega}; }
    friend State operator*(const L& s, const State& a) { return {s * a.w, s * a.omega}; }
  };

  static Params<double> params(const MachineParams<double>& m, const double* v, double) {
    return {m.Lr / m.Lm, (m.Ls * m.Lr - m.Lm * m.Lm) / m.Lm, m.Rs, v[0], v[1]};
  }
  // The low-passed flux in the steady state of the guess: psi j w_s/(j w_s + omega_c).
  static State<double> start(const Coeffs<double>& mc, const Params<double>& p, const Estimate<double>& g) {
    const double ws = g.omega + mc.a6 * cross(g.psi, g.i) / norm2(g.psi), wc = p.omega_c;
    const double n = ws * ws + wc * wc;
    const Vec2<double> gain = n > 0 ? Vec2<double>{ws * ws / n, ws * wc / n} : Vec2<double>{1, 0};
    return {cmul(gain, g.psi) + p.c_l * g.i, g.omega};
  }

  template <class L>
  static Estimate<L> sample(const DriveConfig&, const Options&, const Coeffs<L>&, const Params<L>& p, State<L>& x,
                            const ObserverInputs<L>& in) {
    return {in.i_meas, x.w - p.c_l * in.i_meas, x.omega, splat<L>(0.0), splat<L>(0.0)};
  }

  // In a steady state every vector rotates at omega_s, w too: its rotation
  // rate minus the slip (2) of the estimated flux is the speed estimate.
  template <class L>
  static State<L> rhs(const DriveConfig&, const Options&, const Coeffs<L>& mc, const Params<L>& p, const State<L>& y,
                      const ObserverInputs<L>& in, const Estimate<L>&) {
    const Vec2<L> i = in.i_meas;
    const Vec2<L> psi = y.w - p.c_l * i;
    State<L> d;
    d.w = p.k_v * (in.u - p.rs * i) - p.omega_c * psi;
    const L omega_s = cross(y.w, d.w) / norm2(y.w);
    const L slip = mc.a6 * cross(psi, i) / norm2(psi);
    d.omega = p.k_w * (omega_s - slip - y.omega);
    return d;
  }

  static int layout(const DriveConfig&, const Options&, StateElem* out) {
    out[0] = {IMR_ELEM(State<double>, w), ElemKind::pair, true};
    out[1] = {IMR_ELEM(State<double>, omega), ElemKind::scalar, false};
    return 2;
  }
};

}  // namespace imr

// The one line that registers it.
#define IMROBUST_EXTRA_OBSERVERS , imr::ToyVoltageModel
