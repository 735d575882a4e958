// Test oracle: the continuous-time equilibrium of the sensorless drive in
// dynamometer mode (speed imposed, torque controlled on the estimated flux),
// solved by Newton from the equations of MODEL.md written independently of
// the kernel's step. The kernel is sampled, so it agrees to O(Ts).
#pragma once

#include <Eigen/Dense>
#include <cmath>

#include "kernels/instance.h"
#include "kernels/observers.h"

namespace imr::testing {

struct Equilibrium {
  double omega_hat;   // the estimate at equilibrium
  double omega_s;     // synchronous frequency
  double torque;      // the plant's electromagnetic torque
  bool converged;
};

// Unknowns, in the frame of the estimated flux psi_hat = (sqrt(x21*), 0):
// i(2), psi(2), i_hat(2), u(2), omega_s, and omega_hat for the AFO.
// The spec's observer is the AFO or the NAFO, its keys as the kernel reads them.
inline Equilibrium sensorless_equilibrium(const InstanceSpec& s, double omega, double torque_ref) {
  const Coeffs<double> pc = coefficients(s.plant_machine), mc = coefficients(s.model_machine);
  const ObserverGains<double> g = FullOrderAfo::params(s.model_machine, s.observer_keys.data(), s.Ts);
  const FullOrderOptions oc = FullOrderAfo::options(s.observer_keys.data());
  const bool afo = s.observer == observer_index(FullOrderAfo::name);
  const int n = afo ? 10 : 9;
  const Vec2<double> psi_hat{std::sqrt(s.p.control.x21_ref), 0};
  auto kf = [&](double w_hat, const Vec2<double>& i_hat, const Vec2<double>& u, double ex) {
    switch (oc.kf) {
      case KfMode::constant: return g.k_f_const;
      case KfMode::omega_hat: return w_hat;
      case KfMode::sign_ref: return omega >= 0 ? 1.0 : -1.0;
      case KfMode::sign_hat: return w_hat >= 0 ? 1.0 : -1.0;
      case KfMode::eq49: return oc.kf_rule_sign * cross(i_hat, u) >= 0 ? 1.0 : -1.0;
      case KfMode::eq50: return oc.kf_rule_sign * ex >= 0 ? 1.0 : -1.0;
    }
    return 1.0;
  };
  auto residual = [&](const Eigen::VectorXd& z) {
    const Vec2<double> i{z[0], z[1]}, psi{z[2], z[3]}, ih{z[4], z[5]}, u{z[6], z[7]};
    const double ws = z[8];
    const Vec2<double> e = ih - i;
    const double ex = cross(e, psi_hat), so = dot(e, psi_hat);
    double wh = afo ? z[9] : 0;
    if (!afo) wh = oc.nafo_sign * g.gamma * (ex + g.k_c * kf(0, ih, u, ex) * so) / norm2(psi_hat);
    const double kc_term = g.k_c * kf(wh, ih, u, ex) * so;
    Eigen::VectorXd r(n);
    const Vec2<double> di = pc.a1 * i + pc.a2 * psi - (pc.a3 * omega) * j(psi) + pc.a4 * u - ws * j(i);
    const Vec2<double> dp = pc.a5 * psi + omega * j(psi) + pc.a6 * i - ws * j(psi);
    const Vec2<double> dih = mc.a1 * ih + mc.a2 * psi_hat - (mc.a3 * wh) * j(psi_hat) + mc.a4 * u - g.c_alpha * e - ws * j(ih);
    const Vec2<double> dph = mc.a5 * psi_hat + wh * j(psi_hat) + mc.a6 * ih - g.c_psi1 * e - (g.c_psi * wh) * j(e) - ws * j(psi_hat);
    r << di.a, di.b, dp.a, dp.b, dih.a, dih.b, dph.a, dph.b, cross(psi_hat, i) - torque_ref / mc.lm_lr;
    if (afo) r[9] = ex + g.gamma1 * wh + kc_term;
    return r;
  };
  const SteadyState<double> ss = steady_state(s.plant_machine, omega, torque_ref, s.p.control.x21_ref);
  Eigen::VectorXd z(n);
  z << ss.i.a, ss.i.b, ss.psi.a, ss.psi.b, ss.i.a, ss.i.b, ss.u.a, ss.u.b, ss.omega_s;
  if (afo) z[9] = omega;
  bool ok = false;
  for (int it = 0; it < 50 && !ok; ++it) {
    const Eigen::VectorXd r = residual(z);
    Eigen::MatrixXd jac(n, n);
    for (int c = 0; c < n; ++c) {
      Eigen::VectorXd zp = z, zm = z;
      const double h = 1e-7 * std::max(1.0, std::fabs(z[c]));
      zp[c] += h, zm[c] -= h;
      jac.col(c) = (residual(zp) - residual(zm)) / (2 * h);
    }
    const Eigen::VectorXd dz = jac.fullPivLu().solve(-r);
    z += dz;
    ok = dz.norm() < 1e-13 && r.norm() < 1e-12;
  }
  const Vec2<double> i{z[0], z[1]}, psi{z[2], z[3]}, ih{z[4], z[5]}, u{z[6], z[7]};
  const Vec2<double> e = ih - i;
  const double ex = cross(e, psi_hat), so = dot(e, psi_hat);
  double wh = afo ? z[9] : oc.nafo_sign * g.gamma * (ex + g.k_c * kf(0, ih, u, ex) * so) / norm2(psi_hat);
  return {wh, z[8], torque(pc, psi, i), ok};
}

}  // namespace imr::testing
