// Linearized stability (kernels/linear.h): the Dual Jacobian against finite
// differences of the kernel, the plant's analytic eigenvalues, the classical
// AFO's unstable region, eigenvalue growth rates against simulated
// perturbations, and the paper's (52)-(53) against the first-principles
// matrix and the kernel.
#include <gtest/gtest.h>

#include <unsupported/Eigen/MatrixFunctions>
#include <cmath>
#include <cstdio>
#include <string>

#include "engine/linear_scans.h"
#include "kernels/linear.h"
#include "tests/kernels/equilibrium.h"
#include "tests/kernels/paper_keys.h"

namespace imr {
namespace {

using engine::apply_model_error;
using engine::Headline;
using engine::headline_min_omega_s;
using engine::ModelError;
using engine::tolerance_box;
using testing::gains_of;
using testing::is_nafo;
using testing::key;
using testing::options_of;
using testing::set_filter;
using testing::set_inputs;
using testing::set_kf;
using testing::set_kind;
using testing::set_method;

constexpr double kRatedRegen = -0.75;

struct Variant {
  const char* name;
  DriveConfig cfg;
  InstanceSpec spec;
};

Variant classical_afo() {
  Variant s{"classical_afo", DriveConfig{}, paper_instance()};
  return s;
}
Variant robust_afo(KfMode kf) {
  Variant s{kf == KfMode::constant ? "robust_afo_const" : "robust_afo_sign_ref", DriveConfig{}, paper_instance()};
  set_kf(s.spec, kf);
  key(s.spec, "k_c") = 6;
  return s;
}
Variant nafo() {
  Variant s{"nafo", DriveConfig{}, paper_instance()};
  set_kind(s.spec, ObserverKind::nafo);
  key(s.spec, "gamma") = 1;
  key(s.spec, "k_c") = 6;
  return s;
}

// One step of the kernel for the spec's observer (the AFO or the NAFO: one block type).
void step_paper(const InstanceSpec& s, Block<double>& b, const DriveConfig& cfg) {
  if (is_nafo(s))
    lin_detail::step_once<FullOrderNafo>(b, cfg);
  else
    lin_detail::step_once<FullOrderAfo>(b, cfg);
}

// The continuous estimator model's equilibrium at a cell's linearized fixed point.
EstimatorPoint estimator_point_of(const CellMap& c, const LinearResult& r) {
  return FullOrderLinear<ObserverKind::afo>::estimator_point(options_of(c.spec), gains_of(c.spec), r.x, r.omega,
                                                             r.omega_hat, r.omega_s, r.sign_arg, c.op.speed);
}

// Central differences of the double kernel's map against the Dual lane.
void expect_jacobian_matches_fd(const CellMap& c, const VecX& z, double ws, const char* what) {
  const MapJacobian jd = map_jacobian(c, z, ws);
  const int n = c.lay.n;
  const VecX f0 = map_value(c, z, ws);
  ASSERT_LT((f0 - jd.f).cwiseAbs().maxCoeff(), 1e-14) << what << ": Dual value differs from the double kernel";
  const double scale = jd.J.cwiseAbs().maxCoeff();
  double worst = 0;
  for (int k = 0; k <= n; ++k) {
    VecX zp = z, zm = z;
    double wp = ws, wm = ws;
    const double h = 1e-6 * std::max(1.0, k < n ? std::fabs(z[k]) : std::fabs(ws));
    if (k < n) {
      zp[k] += h, zm[k] -= h;
    } else {
      wp += h, wm -= h;
    }
    const VecX col = (map_value(c, zp, wp) - map_value(c, zm, wm)) / (2 * h);
    for (int i = 0; i < n; ++i) {
      const double err = std::fabs(col[i] - jd.J(i, k));
      const double rel = err / std::max(std::fabs(jd.J(i, k)), 1e-3 * scale);
      worst = std::max(worst, rel);
      EXPECT_LT(rel, 1e-6) << what << ": d F[" << i << "]/d z[" << k << "] dual " << jd.J(i, k) << " fd " << col[i];
    }
  }
  ::testing::Test::RecordProperty(std::string("fd_worst_rel_") + what, std::to_string(worst));
}

TEST(LinearJacobian, DualEqualsCentralFiniteDifferences) {
  struct Case {
    const char* name;
    Variant s;
    Analysis a;
    OperatingPoint op;
  };
  Variant filt = robust_afo(KfMode::sign_ref);
  filt.cfg.mode = ControlMode::speed;
  set_filter(filt.spec, FilterPlace::s_omega);
  Variant delayed = nafo();
  delayed.spec.p.control.delay = 1;
  set_kf(delayed.spec, KfMode::eq49);
  Variant euler = classical_afo();
  set_method(euler.spec, ObserverMethod::exact_hold);
  euler.cfg.plant = PlantMethod::exact_hold;
  const Case cases[] = {
      {"afo_estimator", classical_afo(), Analysis::estimator, {0.1, kRatedRegen}},
      {"afo_filtered_speed_mode_closed_loop", filt, Analysis::closed_loop, {0.3, 0.4}},
      {"nafo_eq49_delay_closed_loop", delayed, Analysis::closed_loop, {0.5, -0.5}},
      {"afo_exact_hold_closed_loop", euler, Analysis::closed_loop, {-0.2, 0.6}},
  };
  for (const Case& cs : cases) {
    const CellMap c = make_cell_map(cs.s.spec, cs.s.cfg, cs.op, cs.a);
    // Off the equilibrium too: a generic point near the warm start.
    VecX z = c.z0;
    for (int k = 0; k < c.lay.n; ++k) z[k] += 1e-3 * std::sin(1.0 + 3.7 * k);
    expect_jacobian_matches_fd(c, z, c.omega_s0 + 1e-3, cs.name);
  }
}

// The plant block of the map at standstill (and at speed, no load), with
// the controller reading only the observer, is exp(A Ts) rotated back by
// omega_s*Ts, A the machine's complex 2x2 [[a1, a2 - j a3 w], [a6, a5 + j w]].
TEST(LinearJacobian, PlantBlockHasTheMachinesAnalyticEigenvalues) {
  for (double w : {0.0, 0.5, -0.8}) {
    for (PlantMethod pm : {PlantMethod::rk4, PlantMethod::exact_hold}) {
      Variant s = classical_afo();
      s.cfg.plant = pm;
      // Converged steps (the defaults are only as close as the plant's error
      // budget, 1e-6 p.u.): the Jacobian is then exp(A Ts) to rounding.
      s.cfg.plant_substeps = 4;
      s.cfg.hold_terms = 12;
      s.cfg.controller_uses_estimated_current = true;
      const CellMap c = make_cell_map(s.spec, s.cfg, {w, 0.0}, Analysis::closed_loop);
      const MapJacobian jm = map_jacobian(c, c.z0, c.omega_s0);
      const Eigen::Matrix4d P = jm.J.topLeftCorner(4, 4);  // plant i, psi
      const Eigen::Vector4cd ev = P.eigenvalues();
      const Coeffs<double> a = c.spec.p.plant;
      using C = std::complex<double>;
      const C tr = a.a1 + a.a5 + C(0, w);
      const C det = a.a1 * (a.a5 + C(0, w)) - a.a6 * (a.a2 - C(0, a.a3 * w));
      const C disc = std::sqrt(tr * tr - 4.0 * det);
      const double Ts = c.cfg.Ts, ws = c.omega_s0;
      EXPECT_NEAR(ws, w, 1e-15);
      C expect[4];
      expect[0] = std::exp((0.5 * (tr + disc) - C(0, ws)) * Ts);
      expect[1] = std::exp((0.5 * (tr - disc) - C(0, ws)) * Ts);
      expect[2] = std::conj(expect[0]);
      expect[3] = std::conj(expect[1]);
      for (const C& e : expect) {
        double best = 1e9;
        for (int k = 0; k < 4; ++k) best = std::min(best, std::abs(ev[k] - e));
        EXPECT_LT(best, 1e-11) << "w " << w << " eigenvalue " << e;
      }
      if (w == 0.0) {
        // At standstill the roots are real: -0.365 and -0.0068 (rotor time constant).
        EXPECT_NEAR((0.5 * (tr - disc)).imag(), 0.0, 1e-15);
      }
    }
  }
}

// Estimator analysis: unstable speeds at a torque, from a scan.
struct Band {
  double lo = 0, hi = 0;
  int unstable = 0, intervals = 0;
};
// The band's edges are where max_real changes sign (no marginal band here).
Band unstable_band(const Variant& s, double torque, double from, double to, double step) {
  LinearOptions opt;
  opt.tol = 0;
  Band b;
  bool prev = false;
  for (double w = from; w <= to + 1e-12; w += step) {
    const LinearResult r = linearize(s.spec, s.cfg, {w, torque}, opt);
    const bool u = r.cls == LinearClass::unstable;
    if (u && !prev) {
      ++b.intervals;
      if (b.intervals == 1) b.lo = w;
    }
    if (u) b.hi = w, ++b.unstable;
    prev = u;
  }
  return b;
}

TEST(LinearClassicalAfo, UnstableOnlyInLowSpeedRegenerationWithInnerEdgeOnZeroSynchronousFrequency) {
  const Variant s = classical_afo();
  const Coeffs<double> a = coefficients(s.spec.plant_machine);
  for (double T : {kRatedRegen, -0.5, -0.25, 0.5, 0.75}) {
    const double step = 0.002;
    const Band b = unstable_band(s, T, -1.0, 1.0, step);
    // omega_s = omega + a6*i_q/psi = 0 at omega0 = -a6*T*Lr/Lm.
    const double omega0 = -a.a6 * T / a.lm_lr;
    std::printf("T = %+.2f: classical AFO linearly unstable for omega in [%+.3f, %+.3f] (omega_s = 0 at %+.4f)\n", T,
                b.lo, b.hi, omega0);
    ASSERT_EQ(b.intervals, 1) << "T " << T;
    // Regenerating side: omega*T < 0; the band's inner edge is the omega_s = 0 line.
    const double inner = T < 0 ? b.lo : b.hi, outer = T < 0 ? b.hi : b.lo;
    EXPECT_NEAR(inner, omega0, 1.5 * step) << "T " << T;
    EXPECT_GT(std::fabs(outer), std::fabs(inner) + 0.02) << "T " << T;
    EXPECT_LT(std::fabs(outer), 0.5) << "T " << T;
    if (T == kRatedRegen) {
      RecordProperty("band_lo", std::to_string(b.lo));
      RecordProperty("band_hi", std::to_string(b.hi));
    }
  }
  // Motoring (omega*T > 0) is stable everywhere scanned.
  for (double T : {0.25, 0.75})
    for (double w = 0.05; w <= 1.0; w += 0.05) {
      EXPECT_EQ(linearize(s.spec, s.cfg, {w, T}).cls, LinearClass::stable) << w << " " << T;
      EXPECT_EQ(linearize(s.spec, s.cfg, {-w, -T}).cls, LinearClass::stable) << -w << " " << -T;
    }
}

// The real-pole instability is the adaptation loop's DC gain turning
// negative: its sign agrees with the eigenvalue classification except in
// cells next to the band's edges.
TEST(LinearClassicalAfo, AdaptationDcGainSignExplainsTheRealPoleInstability) {
  const Variant s = classical_afo();
  int agree = 0, total = 0;
  for (double w = -1.0; w <= 1.0 + 1e-12; w += 0.01) {
    const LinearResult r = linearize(s.spec, s.cfg, {w, kRatedRegen});
    if (r.cls == LinearClass::marginal) continue;
    ++total;
    agree += (r.cls == LinearClass::unstable) == (r.dc_sign < 0);
  }
  EXPECT_GE(agree, total - 2) << agree << " of " << total;
  EXPECT_LT(linearize(s.spec, s.cfg, {0.1, kRatedRegen}).dc_gain, 0);
  EXPECT_GT(linearize(s.spec, s.cfg, {0.1, 0.75}).dc_gain, 0);
  // Frequency response: the bracket follows a speed error with the phase of
  // the electrical poles; at high frequency it rolls off.
  const LinearResult r = linearize(s.spec, s.cfg, {0.5, 0.5});
  const CellMap c = make_cell_map(s.spec, s.cfg, {0.5, 0.5}, Analysis::estimator);
  const EstimatorPoint ep = estimator_point_of(c, r);
  const ObserverGains<double> gains = gains_of(c.spec);
  const double g0 = std::abs(adaptation_tf(c.spec.p.model, gains, true, ep, {0, 0}));
  const double ghi = std::abs(adaptation_tf(c.spec.p.model, gains, true, ep, {0, 100}));
  EXPECT_LT(ghi, 0.1 * g0);
}

// Growth and decay rates of small perturbations in the nonlinear kernel
// against max_real of the linearization.
double simulated_rate(const CellMap& c, const LinearResult& r, double kick, long k0, long k1) {
  Block<double> b = make_block<double>({c.spec});
  b.x = r.x;
  b.x.obs.omega += kick;
  b.x.obs.psi.a += kick;
  const DriveState<double> eq = r.x;
  const bool estimator = c.analysis == Analysis::estimator;
  // Compared in the quotient by rotations: the state is turned back so that
  // the phase-condition element is zero again (a constant phase offset is
  // the eigenvalue 1 the closed-loop analysis removes).
  const int ph = c.lay.phase;
  auto deviation = [&](long) {
    const auto xl = leaf_pointers<double>(b.x);
    const auto el = leaf_pointers<double>(eq);
    const auto x = [&](int k) { return *xl[std::size_t(k)]; };
    const auto e = [&](int k) { return *el[std::size_t(k)]; };
    const double th = -std::atan2(x(c.lay.elem[ph]), x(c.lay.elem[ph - 1]));
    const double cs = std::cos(th), sn = std::sin(th);
    double s2 = 0;
    for (int i = estimator ? c.lay.obs_first : 0; i < c.lay.n; ++i) {
      double v;
      if (c.lay.pair_a[i]) {
        const double xa = x(c.lay.elem[i]), xb = x(c.lay.elem[i + 1]);
        const double ra = xa * cs - xb * sn, rb = xa * sn + xb * cs;
        s2 += (ra - e(c.lay.elem[i])) * (ra - e(c.lay.elem[i]));
        v = rb - e(c.lay.elem[i + 1]);
        ++i;
      } else {
        v = x(c.lay.elem[i]) - e(c.lay.elem[i]);
      }
      s2 += v * v;
    }
    return std::sqrt(s2);
  };
  double d0 = 0;
  for (long k = 0; k < k1; ++k) {
    if (k == k0) d0 = deviation(k);
    step_paper(c.spec, b, c.cfg);
  }
  const double d1 = deviation(k1);
  return std::log(d1 / d0) / (double(k1 - k0) * c.cfg.Ts);
}

TEST(LinearGrowth, EigenvalueRatesMatchSimulatedPerturbations) {
  struct Case {
    const char* name;
    Variant s;
    Analysis a;
    OperatingPoint op;
  };
  const Case cases[] = {
      {"afo_estimator_unstable", classical_afo(), Analysis::estimator, {0.1, kRatedRegen}},
      {"afo_estimator_stable", classical_afo(), Analysis::estimator, {0.5, kRatedRegen}},
      {"afo_closed_loop_unstable", classical_afo(), Analysis::closed_loop, {0.05, kRatedRegen}},
      {"afo_closed_loop_stable", classical_afo(), Analysis::closed_loop, {0.5, kRatedRegen}},
      {"nafo_estimator_stable", nafo(), Analysis::estimator, {0.3, kRatedRegen}},
  };
  for (const Case& cs : cases) {
    LinearOptions opt;
    opt.analysis = cs.a;
    const LinearResult r = linearize(cs.s.spec, cs.s.cfg, cs.op, opt);
    ASSERT_TRUE(r.equilibrium) << cs.name;
    ASSERT_GT(std::fabs(r.max_real), 5e-3) << cs.name;
    const CellMap c = make_cell_map(cs.s.spec, cs.s.cfg, cs.op, cs.a);
    // Long enough for the dominant (real) mode to take over; 2e-7 grows
    // to at most ~1e-5: linear.
    const bool grows = r.max_real > 0;
    const long k1 = long(std::min(400.0, (grows ? 6.0 : 14.0) / std::fabs(r.max_real)) / c.cfg.Ts);
    const long k0 = k1 / 2;
    const double rate = simulated_rate(c, r, grows ? 2e-7 : 1e-5, k0, k1);
    std::printf("%-26s max_real %+.5f  simulated %+.5f\n", cs.name, r.max_real, rate);
    EXPECT_NEAR(rate, r.max_real, 0.03 * std::fabs(r.max_real)) << cs.name;
    EXPECT_EQ(r.cls, r.max_real > 0 ? LinearClass::unstable : LinearClass::stable) << cs.name;
  }
}

// Closed loop: the rotation generator is an eigenvector for 1 (J v = v),
// removed before the spectral radius is taken.
TEST(LinearClosedLoop, RotationEigenvalueRemoved) {
  Variant s = robust_afo(KfMode::sign_ref);
  for (ControlMode mode : {ControlMode::dynamometer, ControlMode::speed}) {
    s.cfg.mode = mode;
    LinearOptions opt;
    opt.analysis = Analysis::closed_loop;
    const LinearResult r = linearize(s.spec, s.cfg, {0.5, 0.5}, opt);
    ASSERT_TRUE(r.equilibrium);
    EXPECT_LT(r.invariance_residual, 1e-10);
    const CellMap c = make_cell_map(s.spec, s.cfg, {0.5, 0.5}, Analysis::closed_loop);
    EXPECT_EQ(r.n_eig, c.lay.n - 1);
    EXPECT_EQ(r.cls, LinearClass::stable);
    EXPECT_LT(r.spectral_radius, 1 - 1e-4);
    // The full Jacobian has the eigenvalue 1 the reduction took out.
    VecX z = c.z0;
    double ws = c.omega_s0;
    MapJacobian jac;
    ASSERT_TRUE(solve_fixed_point(c, z, ws, jac, 30, 1e-11));
    const Eigen::VectorXcd ev = MatX(jac.J.leftCols(c.lay.n)).eigenvalues();
    double best = 1;
    for (int k = 0; k < ev.size(); ++k) best = std::min(best, std::abs(ev[k] - 1.0));
    EXPECT_LT(best, 1e-10);
  }
}

// Biased equilibria are found: the leakage AFO and the NAFO, and model
// errors, against the independent continuous oracle (to O(Ts)) and
// against a long kernel run (exactly).
TEST(LinearEquilibrium, BiasedEquilibriaMatchOracleAndSimulation) {
  struct Case {
    const char* name;
    Variant s;
  };
  Variant leak = classical_afo();
  key(leak.spec, "gamma1") = 0.05;
  Variant rs = robust_afo(KfMode::constant);
  rs.spec.model_machine.Rs *= 1.3;
  rs.spec.model_machine.Rr *= 0.8;
  const Case cases[] = {{"leakage_afo", leak}, {"nafo", nafo()}, {"robust_afo_param_error", rs}};
  for (const Case& cs : cases) {
    LinearOptions opt;
    opt.analysis = Analysis::closed_loop;
    const double w = 0.5, T = 0.5;
    const LinearResult r = linearize(cs.s.spec, cs.s.cfg, {w, T}, opt);
    ASSERT_TRUE(r.equilibrium) << cs.name;
    InstanceSpec sp = cs.s.spec;
    start_at_operating_point(sp, w, T, 0, 0);
    prepare(sp, cs.s.cfg.Ts);
    const testing::Equilibrium eq = testing::sensorless_equilibrium(sp, w, T);
    ASSERT_TRUE(eq.converged);
    const double bias = eq.omega_hat - w;
    EXPECT_GT(std::fabs(r.speed_bias), 1e-4) << cs.name;
    EXPECT_NEAR(r.speed_bias, bias, 4e-4 + 0.08 * std::fabs(bias)) << cs.name;
    // The kernel from the solved equilibrium stays there.
    const CellMap c = make_cell_map(cs.s.spec, cs.s.cfg, {w, T}, Analysis::closed_loop);
    Block<double> b = make_block<double>({c.spec});
    b.x = r.x;
    for (int k = 0; k < 2000; ++k) step_paper(c.spec, b, c.cfg);
    const double wh = !is_nafo(cs.s.spec) ? b.x.obs.omega : b.x.obs.omega;
    EXPECT_NEAR(wh - w, r.speed_bias, 1e-9) << cs.name;
    std::printf("%-24s bias %+.6f (continuous oracle %+.6f)\n", cs.name, r.speed_bias, bias);
  }
}

TEST(LinearClasses, DiscontinuityAndLimits) {
  // (50): with exact parameters the bracket is small but not zero at the
  // sampled equilibrium (the kernel's O(Ts) bias); inside a hysteresis band
  // wider than it, the held sign is ambiguous.
  Variant s = robust_afo(KfMode::eq50);
  const LinearResult r50 = linearize(s.spec, s.cfg, {0.5, 0.5});
  EXPECT_NE(r50.cls, LinearClass::discontinuity);
  key(s.spec, "hysteresis") = 2 * std::fabs(r50.sign_arg);
  EXPECT_EQ(linearize(s.spec, s.cfg, {0.5, 0.5}).cls, LinearClass::discontinuity);
  Variant sr = robust_afo(KfMode::sign_ref);
  EXPECT_EQ(linearize(sr.spec, sr.cfg, {0.0, 0.5}).cls, LinearClass::discontinuity);
  EXPECT_EQ(linearize(sr.spec, sr.cfg, {0.3, 0.5}).cls, LinearClass::stable);
  EXPECT_EQ(linearize(sr.spec, sr.cfg, {0.3, 0.95}).cls, LinearClass::out_of_range);
  EXPECT_EQ(linearize(sr.spec, sr.cfg, {1.6, 0.5}).cls, LinearClass::out_of_range);  // beyond the voltage circle
}

// The class band is each cell's own accuracy of max_real: the dominant
// eigenvalue's condition number times the matrix's rounding. A normal
// matrix's bound is rounding-sized; a Jordan block's is infinite (its
// eigenvalue moves by the square root of a perturbation); a kernel cell's
// is far inside the old fixed band of 1e-3.
TEST(LinearClasses, ToleranceIsTheEigenvaluesAccuracy) {
  const double Ts = DriveConfig{}.Ts;
  MatX d = MatX::Zero(2, 2);
  d(0, 0) = 0.99, d(1, 1) = 0.5;
  LinearResult a;
  lin_detail::fill_spectrum(a, d, Ts);
  EXPECT_NEAR(a.condition, 1.0, 1e-12);
  EXPECT_LT(a.tolerance, 1e-12);  // 16 n u |M| / (rho Ts) = 1.7e-13
  MatX jb = d;
  jb(1, 1) = 0.99, jb(0, 1) = 1;
  LinearResult b;
  lin_detail::fill_spectrum(b, jb, Ts);
  EXPECT_GT(b.tolerance, 1e-6);
  const Variant c = classical_afo();
  for (const OperatingPoint op : {OperatingPoint{0.5, 0.5}, OperatingPoint{0.05, -0.75}, OperatingPoint{-0.3, 0.2}}) {
    const LinearResult r = linearize(c.spec, c.cfg, op);
    EXPECT_GT(r.tolerance, 0);
    EXPECT_LT(r.tolerance, 1e-8) << op.speed << ", " << op.torque;
  }
  // A fixed band, when asked for, is used as it is.
  LinearOptions o;
  o.tol = 0.05;
  const LinearResult f = linearize(c.spec, c.cfg, {0.05, -0.75}, o);
  EXPECT_EQ(f.tolerance, 0.05);
  EXPECT_EQ(f.cls, LinearClass::marginal);  // max_real +0.0143
  EXPECT_EQ(linearize(c.spec, c.cfg, {0.05, -0.75}).cls, LinearClass::unstable);
}

// The paper's Fig. 7 (omega = 0.03, T = -0.8, estimator, k_f = 1): the AFO
// is unstable for small k_c and stable for large, the paper putting the
// change at k_c = 0.5. Here max Re(s) crosses zero at k_c = 1.48 (bisection;
// +0.0049 at 0, +0.0021 at 0.5): studies/fig7.toml does not reproduce the
// paper's 0.5. The NAFO is stable at every k_c, as the paper says.
TEST(LinearPaperFigures, FigureSevenCrossingIsNearOnePointFive) {
  auto max_real_at = [](bool is_nafo, double kc) {
    Variant v = is_nafo ? nafo() : robust_afo(KfMode::constant);
    key(v.spec, "k_c") = kc;
    return linearize(v.spec, v.cfg, {0.03, -0.8}).max_real;
  };
  EXPECT_GT(max_real_at(false, 0.5), 0.002);
  double lo = 0.5, hi = 3.0;
  ASSERT_LT(max_real_at(false, hi), 0);
  for (int k = 0; k < 30; ++k) {
    const double mid = 0.5 * (lo + hi);
    (max_real_at(false, mid) > 0 ? lo : hi) = mid;
  }
  EXPECT_GT(lo, 1.4);
  EXPECT_LT(lo, 1.55);
  for (double kc : {0.0, 0.5, 1.0, 2.0, 5.0}) EXPECT_LT(max_real_at(true, kc), 0) << kc;
}

// Mirror symmetry: with k_f = sgn(omega_ref) the map is symmetric under
// (omega, T) -> (-omega, -T); with a constant k_f it is not.
TEST(LinearClasses, MirrorSymmetry) {
  const Variant sr = robust_afo(KfMode::sign_ref);
  const LinearResult a = linearize(sr.spec, sr.cfg, {0.2, -0.6}), b = linearize(sr.spec, sr.cfg, {-0.2, 0.6});
  EXPECT_NEAR(a.max_real, b.max_real, 1e-10);
  EXPECT_NEAR(a.speed_bias, -b.speed_bias, 1e-12);
  const Variant sc = robust_afo(KfMode::constant);
  const LinearResult c = linearize(sc.spec, sc.cfg, {0.2, -0.6}), d = linearize(sc.spec, sc.cfg, {-0.2, 0.6});
  EXPECT_GT(std::fabs(c.max_real - d.max_real), 1e-3);
}

// ---- the paper's (52)-(53) --------------------------------------------------

TEST(LinearPaper, CorrectedMatrix53EqualsFirstPrinciples) {
  for (double w : {-1.0, -0.1, 0.03, 0.5, 1.0})
    for (double T : {-0.8, 0.0, 0.8})
      for (double kc : {0.0, 0.5, 6.0})
        for (double g1 : {0.0, 1.0}) {
          InstanceSpec s = paper_instance();
          key(s, "c_alpha") = 5, key(s, "c_psi") = 0.5, key(s, "gamma") = 0.5;
          key(s, "k_c") = kc, key(s, "gamma1") = g1;
          const ObserverGains<double> gains = gains_of(s);
          const Coeffs<double> a = coefficients(s.model_machine);
          const EstimatorPoint ep = exact_estimator_point(s.plant_machine, w, T, 1.0, 1.0);
          const Eigen::MatrixXd A = estimator_matrix(a, gains, true, options_of(s), ep);
          const Paper52 p52 = paper_equilibrium_52(s.plant_machine, T, 1.0, w, true);
          EXPECT_NEAR(p52.omega_psi, ep.omega_s, 1e-15);
          EXPECT_NEAR(p52.i_sq, ep.i.b, 1e-15);
          const auto P = paper_matrix_53(a, gains, w, 1.0, 0.0, p52.omega_psi, kc, kFix53All);
          EXPECT_LT((P - A).cwiseAbs().maxCoeff(), 1e-14);
          // The printed matrix differs exactly at the documented entries.
          const auto Pp = paper_matrix_53(a, gains, w, 1.0, 0.0, p52.omega_psi, kc);
          for (int i = 0; i < 5; ++i)
            for (int j = 0; j < 5; ++j) {
              const bool documented = (i == j && i < 2) || (i == 2 && j == 1) || (i == 3 && j == 0) ||
                                      (i == 4 && (j == 0 || j == 1 || j == 4));
              if (!documented) {
                EXPECT_EQ(Pp(i, j), P(i, j)) << i << "," << j;
              }
            }
        }
  // (52) as printed: a6 multiplies the speed, and T/(a4 psi) is not i_sq.
  const Paper52 printed = paper_equilibrium_52(table1_pu(), 0.8, 1.0, 1.0, false);
  const Paper52 fixed = paper_equilibrium_52(table1_pu(), 0.8, 1.0, 1.0, true);
  EXPECT_GT(std::fabs(printed.omega_psi - fixed.omega_psi), 0.9);
  EXPECT_GT(std::fabs(printed.i_sq - fixed.i_sq), 0.5);
}

// The first-principles continuous matrix against the kernel's exact sampled
// Jacobian: J_oo = expm(A Ts) up to the sampled-data terms (held inputs,
// the rotating plant seen through held samples); the printed (53) is far off.
// The robust AFO is compared with its speed-law inputs re-evaluated per RK
// stage: held per sample (the DSP's way, the default), s_omega enters the
// k_c term one sample late, which moves J by ~0.04-0.15 (and moves the
// spectrum; see LINEAR.md).
TEST(LinearPaper, KernelJacobianIsExpOfTheCorrectedMatrix) {
  Variant robust = robust_afo(KfMode::constant);
  set_inputs(robust.spec, SpeedLawInputs::per_stage);
  for (const Variant& s : {classical_afo(), robust})
    for (double w : {-0.5, 0.1, 0.5, 1.0})
      for (double T : {-0.75, 0.5}) {
        const CellMap c = make_cell_map(s.spec, s.cfg, {w, T}, Analysis::estimator);
        VecX z = c.z0;
        double ws = c.omega_s0;
        MapJacobian jac;
        ASSERT_TRUE(solve_fixed_point(c, z, ws, jac, 30, 1e-11));
        const MatX Jz = jac.J.leftCols(c.lay.n);
        const Eigen::MatrixXd Joo = analysed_matrix(c, Jz, z, nullptr);
        const LinearResult r = linearize(s.spec, s.cfg, {w, T});
        const EstimatorPoint ep = estimator_point_of(c, r);
        const Coeffs<double> a = c.spec.p.model;
        const ObserverGains<double> gains = gains_of(c.spec);
        const Eigen::MatrixXd A = estimator_matrix(a, gains, !is_nafo(s.spec), options_of(c.spec), ep);
        const double Ts = c.cfg.Ts;
        const Eigen::MatrixXd E = (A * Ts).exp();
        const double err = (Joo - E).cwiseAbs().maxCoeff();
        const bool classical = gains_of(s.spec).k_c == 0;
        EXPECT_LT(err, classical ? 5e-3 : 2.5e-2) << s.name << " w " << w << " T " << T;
        // Dominant continuous eigenvalue against the kernel's max_real.
        const Eigen::VectorXcd ev = A.eigenvalues();
        double mr = -1e9;
        for (int k = 0; k < ev.size(); ++k) mr = std::max(mr, ev[k].real());
        EXPECT_NEAR(mr, r.max_real, 2e-3 + (classical ? 0.1 : 0.15) * std::fabs(r.max_real)) << s.name << " w " << w
                                                                                              << " T " << T;
        // The printed (53) in the same frame.
        const double kc = gains.k_c * ep.k_f;
        const Paper52 p52 = paper_equilibrium_52(c.spec.plant_machine, T, 1.0, w, false);
        const auto Pp = paper_matrix_53(a, gains, ep.omega_hat, ep.psi_hat.a, ep.psi_hat.b, p52.omega_psi, kc);
        const Eigen::MatrixXd Ep = (Eigen::MatrixXd(Pp) * Ts).exp();
        EXPECT_GT((Joo - Ep).cwiseAbs().maxCoeff(), 30 * err) << s.name;
        const Eigen::VectorXcd evp = Eigen::MatrixXd(Pp).eigenvalues();
        double mrp = -1e9;
        for (int k = 0; k < 5; ++k) mrp = std::max(mrp, evp[k].real());
        EXPECT_GT(mrp, 0.5);  // a1 + c_alpha > 0: printed (53) is unstable everywhere
      }
}

// ---- cost --------------------------------------------------------------------

// The 201 x 81 estimator grid: every cell has an equilibrium and the
// classical AFO's band is in it. (Its cost is measured by `imrobust
// linearize studies/linear_map.toml`, whose manifest records the wall time;
// timings do not belong in tests.)
TEST(LinearGrid, EstimatorGrid201x81HasEveryEquilibriumAndTheBand) {
  const Variant s = classical_afo();
  int counts[kLinearClassCount] = {};
  for (int i = 0; i < 201; ++i)
    for (int k = 0; k < 81; ++k) {
      const LinearResult r = linearize(s.spec, s.cfg, {-1.0 + 0.01 * i, -0.9 + 0.0225 * k});
      ++counts[int(r.cls)];
    }
  // Cells on the outer edge of the band (a real eigenvalue at 1) are marginal.
  EXPECT_EQ(counts[int(LinearClass::no_equilibrium)], 0);
  EXPECT_GT(counts[int(LinearClass::unstable)], 0);
}

// Newton from the analytic warm start (observer = plant) once settled on
// other roots for the NAFO: a far branch (bias -0.58 at omega 0.505 with Rs,
// Rr +10 %, Lm -5 %) and a spurious near one (bias -0.43, max Re(s) ~ +10
// at isolated speeds 0.34..0.35, exact model). The continuation from an
// exact warm start finds the operating point's own equilibrium: small
// bias, stable, and a fixed point of the kernel.
// The headline's tolerance set: 2^k corners of the nonzero fractions plus the
// nominal point, and the nominal point once when every fraction is 0.
TEST(ToleranceBox, CornersOfTheNonzeroFractionsPlusTheNominalPoint) {
  EXPECT_EQ(tolerance_box(0, 0, 0, 0).size(), 1u);
  EXPECT_EQ(tolerance_box(0.1, 0, 0, 0).size(), 3u);
  const std::vector<ModelError> box = tolerance_box(0.10, 0.10, 0.05, 0.0);
  ASSERT_EQ(box.size(), 9u);
  EXPECT_EQ(box[0].Rs, 1.0);
  EXPECT_EQ(box[1].Rs, 0.9);
  EXPECT_EQ(box[8].Lm, 1.05);
  EXPECT_EQ(box[8].Lsigma, 1.0);
}

TEST(LinearEquilibrium, ContinuationStaysOnTheOperatingPointsBranch) {
  const Variant s = nafo();
  for (const double w : {0.3475, 0.505}) {
    for (const ModelError& e : tolerance_box(0.10, 0.10, 0.05, 0.0)) {
      InstanceSpec sp = s.spec;
      apply_model_error(sp, e);
      const LinearResult r = linearize(sp, s.cfg, {w, -0.74});
      ASSERT_TRUE(r.equilibrium) << w << " Rs " << e.Rs << " Rr " << e.Rr << " Lm " << e.Lm;
      EXPECT_EQ(r.cls, LinearClass::stable) << w << " Rs " << e.Rs << " Rr " << e.Rr << " Lm " << e.Lm;
      EXPECT_LT(std::fabs(r.speed_bias), 0.05) << w;
      EXPECT_LT(r.max_real, -0.05) << w;
      const CellMap c = make_cell_map(sp, s.cfg, {w, -0.74}, Analysis::estimator);
      Block<double> b = make_block<double>({c.spec});
      b.x = r.x;
      for (int k = 0; k < 200; ++k) step_paper(c.spec, b, c.cfg);
      EXPECT_NEAR(b.x.obs.omega - w, r.speed_bias, 1e-9) << w;
    }
  }
}

// ---- the headline numbers -----------------------------------------------------

TEST(LinearHeadline, SmallestSynchronousFrequencyHoldingRatedRegeneration) {
  // Tolerance set: Rs and Rr of the model +-10%, Lm +-5% (2^3 corners + nominal).
  const std::vector<ModelError> box = tolerance_box(0.10, 0.10, 0.05, 0.0);
  std::vector<double> speeds;
  // Regenerating side from 0.6 p.u. down (the robust AFO with held inputs
  // loses stability above about 0.8 p.u. at this torque: LINEAR.md).
  for (double w = 0.6; w >= -0.1 + 1e-12; w -= 0.0025) speeds.push_back(w);
  double first = -1;
  for (const Variant& s : {classical_afo(), robust_afo(KfMode::constant), robust_afo(KfMode::sign_ref), nafo()}) {
    const Headline h = headline_min_omega_s(s.spec, s.cfg, -0.74, speeds, box);
    std::printf("%-20s rated regeneration (-0.74) held down to omega = %+.4f, |omega_s| = %.4f (fails at %+.4f)\n",
                s.name, h.speed, std::fabs(h.omega_s), h.first_failure);
    RecordProperty(std::string("headline_omega_s_") + s.name, std::to_string(std::fabs(h.omega_s)));
    ASSERT_TRUE(h.found) << s.name;
    if (first < 0) first = std::fabs(h.omega_s);
  }
  EXPECT_GT(first, 0.05);  // the classical AFO fails well above omega_s = 0
  // The NAFO holds rated regeneration down to about the robust AFO's
  // |omega_s| (both fail just inside the omega_s = 0 line, omega ~ 0.0275).
  const Headline hn = headline_min_omega_s(nafo().spec, nafo().cfg, -0.74, speeds, box);
  EXPECT_LT(std::fabs(hn.omega_s), 0.02);
}

}  // namespace
}  // namespace imr
