// Induction machine in per-unit, stationary frame: equations (1)-(3) of the
// paper, coefficients (4)-(5), its analytic steady state, and the two ways the
// plant is advanced over one sample with the voltage held.
#pragma once

#include "kernels/vec2.h"

namespace imr {

template <class L>
struct MachineParams {
  L Rs, Rr, Lm, Ls, Lr;
  L J;  // inertia in p.u. (J = omega_b * T_M); MODEL.md default 62.83
};

// Table I, p.u. column (the source of truth, see kernels/README.md).
inline MachineParams<double> table1_pu() { return {0.035, 0.032, 1.95, 2.04, 2.04, 62.83185307179586}; }

// The physically independent inductances are Lm and the two leakages
// Ls - Lm, Lr - Lm: set through them, w_sigma = Ls Lr - Lm^2 stays positive
// for any positive values (every perturbation of the inductances uses this).
inline double leakage_s(const MachineParams<double>& m) { return m.Ls - m.Lm; }
inline double leakage_r(const MachineParams<double>& m) { return m.Lr - m.Lm; }
inline void set_inductances(MachineParams<double>& m, double Lm, double leak_s, double leak_r) {
  m.Lm = Lm;
  m.Ls = Lm + leak_s;
  m.Lr = Lm + leak_r;
}

// The torque limit enters the speed controller as a limit on x12* =
// T*/(Lm/Lr), in the drive model's inductances.
inline double x12_limit_of_torque(double torque_limit, const MachineParams<double>& model) {
  return torque_limit * model.Lr / model.Lm;
}
inline double torque_of_x12_limit(double x12_limit, const MachineParams<double>& model) {
  return x12_limit * model.Lm / model.Lr;
}

// Steady state in the rotor-flux frame: omega_s = omega + Rr T / |psi_r|^2
// (p.u.), the stator (synchronous) frequency of a rotor speed and torque,
// and back; on the line omega_s = 0, T = slope * omega.
inline double stator_frequency(double omega, double torque, double Rr, double psi_sq) {
  return omega + Rr * torque / psi_sq;
}
inline double rotor_speed_of(double omega_s, double torque, double Rr, double psi_sq) {
  return omega_s - Rr * torque / psi_sq;
}
inline double zero_frequency_slope(double Rr, double psi_sq) { return -psi_sq / Rr; }

template <class L>
struct Coeffs {
  L a1, a2, a3, a4, a5, a6;
  L lm_lr;  // Lm / Lr: torque factor Te = Lm/Lr * (psi x i)
  L inv_J;
};

// (4)-(5)
template <class L>
Coeffs<L> coefficients(const MachineParams<L>& p) {
  const L w_sigma = p.Lr * p.Ls - p.Lm * p.Lm;
  const L one = splat<L>(1.0);
  return {
      -(p.Rs * p.Lr * p.Lr + p.Rr * p.Lm * p.Lm) / (p.Lr * w_sigma),
      p.Rr * p.Lm / (p.Lr * w_sigma),
      p.Lm / w_sigma,
      p.Lr / w_sigma,
      -p.Rr / p.Lr,
      p.Rr * p.Lm / p.Lr,
      p.Lm / p.Lr,
      one / p.J,
  };
}

template <class L>
struct PlantState {
  Vec2<L> i, psi;  // stator current, rotor flux
  L omega;         // rotor speed (electrical, p.u.)

  friend PlantState operator+(const PlantState& x, const PlantState& y) {
    return {x.i + y.i, x.psi + y.psi, x.omega + y.omega};
  }
  friend PlantState operator*(const L& s, const PlantState& x) { return {s * x.i, s * x.psi, s * x.omega}; }
};

template <class L>
[[gnu::always_inline]] inline L torque(const Coeffs<L>& c, const Vec2<L>& psi, const Vec2<L>& i) {
  return c.lm_lr * cross(psi, i);
}

// (1)-(3). `mech` is 1 where the mechanical equation runs (speed control) and
// 0 where the load machine imposes the speed (dynamometer mode).
template <class L>
[[gnu::always_inline]] inline PlantState<L> plant_rhs(const Coeffs<L>& c, const PlantState<L>& x,
                                                      const Vec2<L>& u, const L& load, const L& mech) {
  return {
      c.a1 * x.i + c.a2 * x.psi - (c.a3 * x.omega) * j(x.psi) + c.a4 * u,  // (1)
      c.a5 * x.psi + x.omega * j(x.psi) + c.a6 * x.i,                       // (2)
      mech * (torque(c, x.psi, x.i) - load) * c.inv_J,                      // (3)
  };
}

// Classical RK4 step for any state with + and scalar *. `rhs(t_offset, x)`.
template <class L, class State, class Rhs>
[[gnu::always_inline]] inline State rk4_step(const State& x, const L& h, Rhs&& rhs) {
  const L half = splat<L>(0.5) * h;
  const State k1 = rhs(splat<L>(0.0), x);
  const State k2 = rhs(half, x + half * k1);
  const State k3 = rhs(half, x + half * k2);
  const State k4 = rhs(h, x + h * k3);
  const L sixth = h / splat<L>(6.0);
  return x + sixth * (k1 + splat<L>(2.0) * k2 + splat<L>(2.0) * k3 + k4);
}

// Exact solution of d/dt [i; psi] = M [i; psi] + [b_i; b_psi] over h with M
// (complex 2x2) and the inputs held: the series x + sum_k h^k/k! M^(k-1) (M x + b),
// truncated at `terms` (12 terms: below rounding for |M h| <= 0.5, i.e.
// |omega| up to about 1.5 p.u. at Ts = 150 us).
template <class L>
struct Complex2x2 {
  Vec2<L> m11, m12, m21, m22;
};
template <class L>
[[gnu::always_inline]] inline void linear_hold_step(const Complex2x2<L>& m, const Vec2<L>& b1,
                                                    const Vec2<L>& b2, Vec2<L>& x1, Vec2<L>& x2,
                                                    const L& h, int terms) {
  Vec2<L> t1 = cmul(m.m11, x1) + cmul(m.m12, x2) + b1;
  Vec2<L> t2 = cmul(m.m21, x1) + cmul(m.m22, x2) + b2;
  t1 = h * t1;
  t2 = h * t2;
  Vec2<L> s1 = t1, s2 = t2;
  for (int k = 2; k <= terms; ++k) {
    const L f = h / splat<L>(double(k));
    const Vec2<L> n1 = f * (cmul(m.m11, t1) + cmul(m.m12, t2));
    const Vec2<L> n2 = f * (cmul(m.m21, t1) + cmul(m.m22, t2));
    t1 = n1;
    t2 = n2;
    s1 += t1;
    s2 += t2;
  }
  x1 += s1;
  x2 += s2;
}

// Plant electrical part with omega frozen over the sample, as a complex system.
template <class L>
[[gnu::always_inline]] inline Complex2x2<L> plant_matrix(const Coeffs<L>& c, const L& omega) {
  const L zero = splat<L>(0.0);
  return {{c.a1, zero}, {c.a2, -(c.a3 * omega)}, {c.a6, zero}, {c.a5, omega}};
}

// Analytic steady state of an operating point, in a frame aligned with the
// rotor flux (psi on the alpha axis). From (1)-(2) in the synchronous frame:
// i_d = psi/Lm, i_q = T*Lr/(Lm*psi), omega_s = omega + a6*i_q/psi.
template <class L>
struct SteadyState {
  Vec2<L> i, psi, u;
  L omega, omega_s, torque;
};

template <class L>
SteadyState<L> steady_state(const MachineParams<L>& p, const L& omega, const L& torque_pu, const L& psi_sq) {
  const Coeffs<L> c = coefficients(p);
  const L psi_d = lane_sqrt(psi_sq);
  const L zero = splat<L>(0.0);
  const Vec2<L> psi{psi_d, zero};
  const Vec2<L> i{psi_d / p.Lm, torque_pu * p.Lr / (p.Lm * psi_d)};
  const L omega_s = omega + c.a6 * i.b / psi_d;
  // 0 = a1 i + a2 psi - a3 omega j(psi) + a4 u - j omega_s i
  const Vec2<L> rest = c.a1 * i + c.a2 * psi - (c.a3 * omega) * j(psi) - omega_s * j(i);
  const Vec2<L> u = (splat<L>(-1.0) / c.a4) * rest;
  return {i, psi, u, omega, omega_s, torque_pu};
}

}  // namespace imr
