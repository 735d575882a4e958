// The continuous-time estimator Jacobian of (51)-(53), twice: written from
// first principles (the observer (6)-(9), (19)-(20), (21)/(23)/(28) or (48)
// linearized in a frame rotating at the synchronous frequency, with the
// plant's current and voltage fixed), and as printed in the paper, with
// each misprint switchable. Both are cross-checks of the kernel's exact
// sampled Jacobian (kernels/linear.h); the adaptation loop's transfer
// function (the literature's criterion) is built on the first one.
// Misprints and readings: kernels/LINEAR.md.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <complex>

#include "kernels/instance.h"
#include "kernels/full_order.h"

namespace imr {

// The equilibrium of the estimator, in one frame (any angle: the spectrum
// does not depend on it; the paper's entries are in the plant-flux frame).
struct EstimatorPoint {
  Vec2<double> i{}, psi_hat{}, i_hat{};  // plant current, estimated flux and current
  double omega = 0, omega_hat = 0;       // true and estimated rotor speed
  double omega_s = 0;                    // synchronous frequency (the frame's speed)
  double k_f = 1;                        // the multiplier of k_c at the equilibrium
  bool kf_is_omega_hat = false;          // (30): k_f*... = omega_hat, differentiated too
};

// Exact-parameter equilibrium from the plant's analytic steady state (52)
// read correctly: psi_hat = psi = (sqrt(x21*), 0), i_hat = i, omega_hat = omega.
inline EstimatorPoint exact_estimator_point(const MachineParams<double>& plant, double omega, double torque_pu,
                                            double psi_sq, double k_f) {
  const SteadyState<double> ss = steady_state(plant, omega, torque_pu, psi_sq);
  EstimatorPoint p;
  p.i = ss.i;
  p.psi_hat = ss.psi;
  p.i_hat = ss.i;
  p.omega = omega;
  p.omega_hat = omega;
  p.omega_s = ss.omega_s;
  p.k_f = k_f;
  return p;
}

// The electrical part with the speed as an input: d x_e/dt = Aee x_e + b w^,
// x_e = (i^_d, i^_q, psi^_d, psi^_q); and the adaptation bracket
// eps = i~ x psi^ + k_c k_f s_omega (+ gamma1 w^ for the AFO) linearized:
// d eps = C x_e + D w^.
struct EstimatorBlocks {
  Eigen::Matrix4d Aee;
  Eigen::Vector4d b;
  Eigen::RowVector4d C;
  double D = 0;
  double eps = 0;  // the bracket's value at the equilibrium (without gamma1 w^)
};

// A complex gain k as the real 2x2 matrix of x -> k*x.
inline Eigen::Matrix2d complex_gain_matrix(const Vec2<double>& k) {
  Eigen::Matrix2d m;
  m << k.a, -k.b, k.b, k.a;
  return m;
}

// d(gain)/d(w^) of each design of kernels/observer.h at w^ (the signs in
// inverse_gamma and hinkkanen_luomi are piecewise constant: zero slope).
inline ComplexGain<double> designed_gain_slope(GainDesign d, const Coeffs<double>& a, const ObserverGains<double>& g,
                                               double wh) {
  switch (d) {
    case GainDesign::paper: return {{0, 0}, {0, g.c_psi}};
    case GainDesign::kubota: return {{0, -(g.pole_factor - 1)}, {0, (g.pole_factor - 1) / a.a3}};
    case GainDesign::hinkkanen_luomi: {
      if (std::fabs(wh) <= g.omega_lambda) break;  // lambda' = lambda0, constant
      const double dlp = -g.lambda0 * g.omega_lambda / (wh * std::fabs(wh));  // d(lambda0 omega_lambda/|w^|)/dw^
      const double sg = wh < 0 ? -1 : 1;
      return {{2 * a.a4 * dlp, 0}, {-dlp / a.lm_lr, sg * dlp / a.lm_lr}};
    }
    case GainDesign::sangwongwanich: return {{0, g.kappa * a.a4}, {0, 0}};
    case GainDesign::zero:
    case GainDesign::inverse_gamma: break;
  }
  return {{0, 0}, {0, 0}};
}

inline EstimatorBlocks estimator_blocks(const Coeffs<double>& a, const ObserverGains<double>& g, bool afo,
                                        const EstimatorPoint& p, GainDesign design = GainDesign::paper) {
  EstimatorBlocks r;
  const Eigen::Matrix2d I = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d J2;
  J2 << 0, -1, 1, 0;  // j(x) = (-x_b, x_a)
  const Eigen::Vector2d ph(p.psi_hat.a, p.psi_hat.b);
  const Vec2<double> ev = p.i_hat - p.i;
  const Eigen::Vector2d e(ev.a, ev.b);
  const double wh = p.omega_hat, ws = p.omega_s;
  const ComplexGain<double> kg = designed_gain(design, a, g, wh);
  const ComplexGain<double> dk = designed_gain_slope(design, a, g, wh);
  const Eigen::Matrix2d dki = complex_gain_matrix(dk.k_i), dkpsi = complex_gain_matrix(dk.k_psi);
  r.Aee.block<2, 2>(0, 0) = a.a1 * I - complex_gain_matrix(kg.k_i) - ws * J2;
  r.Aee.block<2, 2>(0, 2) = a.a2 * I - (a.a3 * wh) * J2;
  r.Aee.block<2, 2>(2, 0) = a.a6 * I - complex_gain_matrix(kg.k_psi);
  r.Aee.block<2, 2>(2, 2) = a.a5 * I + (wh - ws) * J2;
  r.b.head<2>() = -a.a3 * (J2 * ph) - dki * e;  // the gains' own dependence on w^ times the error
  r.b.tail<2>() = J2 * ph - dkpsi * e;
  const double kk = g.k_c * p.k_f;
  // eps = e x psi^ = e_a psi_b - e_b psi_a;  s = e . psi^
  const Eigen::RowVector2d deps_de(ph[1], -ph[0]), deps_dpsi(-e[1], e[0]);
  r.C.head<2>() = deps_de + kk * ph.transpose();
  r.C.tail<2>() = deps_dpsi + kk * e.transpose();
  const double s = e.dot(ph);
  r.eps = (e[0] * ph[1] - e[1] * ph[0]) + kk * s;
  r.D = afo ? g.gamma1 + (p.kf_is_omega_hat ? g.k_c * s : 0.0) : 0.0;
  return r;
}

// First-principles continuous estimator matrix: 5x5 for the AFO (states
// i^_d, i^_q, psi^_d, psi^_q, w^ as in (53)), 4x4 for the NAFO (the speed
// (48) substituted; the previous sample's w^ in (30) is not differentiated).
// Unfiltered speed laws only: the kernel's Jacobian covers the filters.
inline Eigen::MatrixXd estimator_matrix(const Coeffs<double>& a, const ObserverGains<double>& g, bool afo,
                                        const FullOrderOptions& oc, const EstimatorPoint& p) {
  const EstimatorBlocks k = estimator_blocks(a, g, afo, p, oc.gain);
  if (afo) {
    Eigen::MatrixXd A(5, 5);
    A.topLeftCorner<4, 4>() = k.Aee;
    A.topRightCorner<4, 1>() = k.b;
    A.bottomLeftCorner<1, 4>() = -(g.gamma * a.a3) * k.C;
    A(4, 4) = -(g.gamma * a.a3) * k.D;
    return A;
  }
  // w^ = sigma*gamma*eps/|psi^|^2
  const double sg = double(oc.nafo_sign) * g.gamma;
  const double p2 = norm2(p.psi_hat);
  Eigen::RowVector4d dw = (sg / p2) * k.C;
  dw[2] -= sg * k.eps * 2 * p.psi_hat.a / (p2 * p2);
  dw[3] -= sg * k.eps * 2 * p.psi_hat.b / (p2 * p2);
  return k.Aee + k.b * dw;
}

// The adaptation loop opened: transfer function from the speed error
// w~ = w^ - w (the plant fixed, so a change of w^) to the adaptation
// bracket, G(s) = C (sI - Aee)^-1 b + D. The AFO closes it with
// dw^/dt = -gamma a3 G w~, the NAFO (working sign) with w^ = -gamma G w~/|psi^|^2:
// both are negative feedback where G > 0. G(0) < 0 is the real-pole
// instability of low-speed regeneration.
inline std::complex<double> adaptation_tf(const Coeffs<double>& a, const ObserverGains<double>& g, bool afo,
                                          const EstimatorPoint& p, std::complex<double> s,
                                          GainDesign design = GainDesign::paper) {
  const EstimatorBlocks k = estimator_blocks(a, g, afo, p, design);
  const Eigen::Matrix4cd M = s * Eigen::Matrix4cd::Identity() - k.Aee.cast<std::complex<double>>();
  const Eigen::Vector4cd x = M.partialPivLu().solve(k.b.cast<std::complex<double>>());
  return (k.C.cast<std::complex<double>>() * x)(0) + k.D;
}

// ---- the full-order observers' hooks of the linearization (kernels/linear.h) ----

// A sign rule at an equilibrium: whether the observer runs one, its argument
// there and the band around zero inside which the equilibrium sits on its
// switching surface.
struct SwitchingRule {
  bool rule = false;
  double argument = 0, band = 0;
};

template <ObserverKind kKind>
struct FullOrderLinear {
  static constexpr bool afo = kKind == ObserverKind::afo;

  // Rule (49) reads the voltage command u[k-1]: it is then a state of the sampled system.
  static bool reads_last_command(const FullOrderOptions& o) { return o.kf == KfMode::eq49; }

  // Observer = plant is an equilibrium at every speed for the AFO without the
  // leakage gamma1; the NAFO's speed (48) (and the AFO's with gamma1, whose
  // dw^/dt = -gamma a3 (eps + gamma1 w^) needs eps = -gamma1 w^) needs a
  // current error, so there it holds at zero speed only.
  static bool exact_start_is_equilibrium(const double* v) { return afo && v[fo_key::gamma1] == 0; }

  // The equilibrium's estimate: the state, with the speed the NAFO computes
  // at the sample (48) (what drive_step uses and holds).
  static ObserverState<double> equilibrium(const DriveConfig& cfg, const FullOrderOptions& o, const Coeffs<double>& mc,
                                           const ObserverGains<double>& g, const ObserverState<double>& x,
                                           const ObserverInputs<double>& in) {
    ObserverState<double> e = x;
    if constexpr (!afo) {
      ObserverState<double> s = x;
      FullOrder<kKind>::template sample<double>(cfg, o, mc, g, s, in);
      e.omega = s.omega;
    }
    return e;
  }

  // The sign rules (sgn w_ref, sgn w^, (49), (50)) at the equilibrium `x`
  // (ideal sensors); `speed_ref` is the operating point's speed.
  static SwitchingRule switching(const FullOrderOptions& o, const ObserverGains<double>& g, const DriveState<double>& x,
                                 double speed_ref) {
    const Vec2<double> e = x.obs.i - x.plant.i;
    SwitchingRule r;
    r.band = g.hysteresis;
    switch (o.kf) {
      case KfMode::constant:
      case KfMode::omega_hat: return r;
      case KfMode::sign_ref: r.argument = speed_ref; break;
      case KfMode::sign_hat: r.argument = x.obs.omega; break;
      case KfMode::eq49: r.argument = o.kf_rule_sign * cross(x.obs.i, x.ctrl.u_prev); break;
      case KfMode::eq50: r.argument = o.kf_rule_sign * cross_error(e, x.obs.psi); break;
    }
    r.rule = true;
    return r;
  }

  // The continuous estimator model's equilibrium data, read off the kernel's
  // fixed point (`x`, the speeds and the sign rule's argument there).
  static EstimatorPoint estimator_point(const FullOrderOptions& o, const ObserverGains<double>& g,
                                        const DriveState<double>& x, double omega, double omega_hat, double omega_s,
                                        double sign_arg, double speed_ref) {
    EstimatorPoint p;
    p.i = x.plant.i;
    p.psi_hat = x.obs.psi;
    p.i_hat = x.obs.i;
    p.omega = omega;
    p.omega_hat = omega_hat;
    p.omega_s = omega_s;
    auto sgn = [&](double v) { return v > 0 ? 1.0 : (v < 0 ? -1.0 : o.sgn_zero); };
    switch (o.kf) {
      case KfMode::constant: p.k_f = g.k_f_const; break;
      case KfMode::omega_hat: p.k_f = omega_hat; p.kf_is_omega_hat = true; break;
      case KfMode::sign_ref: p.k_f = sgn(speed_ref); break;
      case KfMode::sign_hat: p.k_f = sgn(omega_hat); break;
      case KfMode::eq49:
      case KfMode::eq50: p.k_f = sgn(sign_arg); break;
    }
    return p;
  }

  static std::complex<double> adaptation_tf(const Coeffs<double>& model, const ObserverGains<double>& g,
                                            const FullOrderOptions& o, const EstimatorPoint& p, std::complex<double> s) {
    return imr::adaptation_tf(model, g, afo, p, s, o.gain);
  }
};

// ---- the paper's printed (52)-(53) --------------------------------------------

// Corrections, one bit per misprint (kernels/LINEAR.md).
enum Paper53Fix : unsigned {
  kFix53None = 0,
  kFix53CAlpha = 1u << 0,     // (1,1), (2,2): a1 + c_alpha -> a1 - c_alpha
  kFix53CPsi = 1u << 1,       // (3,2), (4,1): -c_psi w^, +c_psi w^ -> +c_psi w^, -c_psi w^ (per (20))
  kFix53AdaptRow = 1u << 2,   // row 5: gamma a7, -gamma a8, gamma1 -> -gamma a3 a7, +gamma a3 a8, -gamma a3 gamma1
  kFix53All = kFix53CAlpha | kFix53CPsi | kFix53AdaptRow,
};

// (53) as printed: states (i^_sd, i^_sq, psi^_rd, psi^_rq, w^), frame rotating
// at omega_psi, omega_s = omega_psi - w^ (slip), a7 = psi^_q + kc psi^_d,
// a8 = psi^_d - kc psi^_q, with kc = k_c*k_f of (28).
inline Eigen::Matrix<double, 5, 5> paper_matrix_53(const Coeffs<double>& a, const ObserverGains<double>& g,
                                                   double omega_hat, double psi_d, double psi_q, double omega_psi,
                                                   double kc, unsigned fixes = kFix53None) {
  const double ca = (fixes & kFix53CAlpha) ? -g.c_alpha : g.c_alpha;
  const double cp = (fixes & kFix53CPsi) ? -g.c_psi : g.c_psi;
  const double wh = omega_hat, wp = omega_psi, ws = omega_psi - omega_hat;
  const double a7 = psi_q + kc * psi_d, a8 = psi_d - kc * psi_q;
  Eigen::Matrix<double, 5, 5> A;
  A << a.a1 + ca, wp, a.a2, a.a3 * wh, a.a3 * psi_q,  //
      -wp, a.a1 + ca, -a.a3 * wh, a.a2, -a.a3 * psi_d,  //
      a.a6, -cp * wh, a.a5, ws, -psi_q,                 //
      cp * wh, a.a6, -ws, a.a5, psi_d,                  //
      g.gamma * a7, -g.gamma * a8, 0, 0, g.gamma1;
  if (fixes & kFix53AdaptRow) {
    A(4, 0) = -g.gamma * a.a3 * a7;
    A(4, 1) = g.gamma * a.a3 * a8;
    A(4, 4) = -g.gamma * a.a3 * g.gamma1;
  }
  return A;
}

// (52) as printed: i_sd = psi*/Lm "= T_L*/(a4 psi*)" (read as i_sq), and
// omega_psi = a6 (i_sq/psi* + w^). Corrected (`fixed`): i_sq = T Lr/(Lm psi*)
// and omega_psi = w + a6 i_sq/psi* (a6 multiplies the slip term only).
struct Paper52 {
  double i_sd, i_sq, omega_psi;
};
inline Paper52 paper_equilibrium_52(const MachineParams<double>& m, double torque_pu, double psi_d, double omega,
                                    bool fixed) {
  const Coeffs<double> a = coefficients(m);
  Paper52 r;
  r.i_sd = psi_d / m.Lm;
  if (fixed) {
    r.i_sq = torque_pu * m.Lr / (m.Lm * psi_d);
    r.omega_psi = omega + a.a6 * r.i_sq / psi_d;
  } else {
    r.i_sq = torque_pu / (a.a4 * psi_d);
    r.omega_psi = a.a6 * (r.i_sq / psi_d + omega);
  }
  return r;
}

}  // namespace imr
