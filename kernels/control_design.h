// The multiscalar controller designed for a machine and a sampling period, by
// one stated rule (studies/README.md, "Your own machine"), for a machine
// whose Table II gains nobody tuned. After the controller's decoupling each
// loop is first order:
//   x12, x22:  dx/dtau = (m - x)/T_v,            1/T_v = -(a1 + a5)
//   x21:       dx21/dtau = (Lm x22 - x21)/T_f,   T_f = Lr / (2 Rr)
//   omega:     J domega/dtau = (Lm/Lr) x12 - T_L
// and each PI's proportional gain puts the loop's pole at a bandwidth tied to
// the sampling rate (the integral, much slower, removes the offset):
//   inner  omega_i = 0.1 / Ts      (a tenth of a radian per sample),
//   flux   omega_f = omega_i / 5,  speed  omega_n = omega_f / 5,
// with the integral's zero at omega_i/16, omega_f/12 and omega_n/2.5 (a 69
// degree phase margin on the speed loop's integrator plant). The constants were
// chosen so that Table I's machine at 150 us gets Table II back within 12 %
// (tests/kernels/control_design_test.cpp); the limits are Table II's, in p.u.
#pragma once

#include "kernels/controller.h"
#include "kernels/machine.h"

namespace imr {

struct LoopBandwidths {
  double inner, flux, speed;  // rad per p.u. time
};

inline LoopBandwidths designed_bandwidths(double Ts) {
  const double inner = 0.1 / Ts;
  return {inner, inner / 5, inner / 25};
}

// Ts in p.u. time (omega_b * seconds). A proportional gain below zero (a
// machine whose current loop is faster than the rule's bandwidth) is
// returned as is: the caller reports it.
inline ControllerParams<double> designed_control(const MachineParams<double>& m, double Ts, double torque_limit,
                                                 double x21_ref) {
  const Coeffs<double> c = coefficients(m);
  const LoopBandwidths w = designed_bandwidths(Ts);
  const double t_v = -1 / (c.a1 + c.a5);
  const double t_f = m.Lr / (2 * m.Rr);
  ControllerParams<double> p{};
  // Discrete PI (kernels/controller.h): y = kp e + sum(ki e), ki per sample.
  const double kp_inner = w.inner * t_v - 1;
  p.x12 = {kp_inner, kp_inner * Ts * w.inner / 16, 4.0};
  p.x22 = p.x12;
  const double kp_flux = (w.flux * t_f - 1) / m.Lm;
  p.flux = {kp_flux, kp_flux * Ts * w.flux / 12, 2.0};
  const double kp_speed = w.speed * m.J * m.Lr / m.Lm;
  p.speed = {kp_speed, kp_speed * Ts * w.speed / 2.5, x12_limit_of_torque(torque_limit, m)};
  p.x21_ref = x21_ref;
  p.u_max = 1.2;
  p.delay = 0;
  return p;
}

// The flux reference |psi_r|^2 at which the rated point (speed, torque in
// p.u.) needs the rated voltage, |u| = 1 p.u.: the upper root, where |u|
// grows with the flux (Table I's machine: 0.88, the paper's 0.9 to 1.0).
// 0 when no flux in (0.05, 4] reaches 1 p.u.
inline double rated_flux_sq(const MachineParams<double>& m, double speed, double torque) {
  const auto excess = [&](double psi_sq) {
    const SteadyState<double> s = steady_state(m, speed, torque, psi_sq);
    return std::sqrt(s.u.a * s.u.a + s.u.b * s.u.b) - 1;
  };
  double hi = 4, lo = hi;
  if (excess(hi) < 0) return 0;
  while (lo > 0.05 && excess(lo) >= 0) lo -= 0.01;
  if (excess(lo) >= 0) return 0;
  for (int k = 0; k < 60; ++k) {
    const double mid = (lo + hi) / 2;
    (excess(mid) >= 0 ? hi : lo) = mid;
  }
  return (lo + hi) / 2;
}

}  // namespace imr
