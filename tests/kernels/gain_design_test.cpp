// Gain designs of kernels/observer.h (`GainDesign`), each against the property
// its source states, checked on what the kernel runs: the estimator's
// one-sample map (kernels/linear.h, Jacobian from the dual-number lane).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include "kernels/linear.h"
#include "tests/kernels/paper_keys.h"

namespace imr {
namespace {

using cd = std::complex<double>;
using testing::gains_of;
using testing::key;
using testing::options_of;
using testing::set_gain;
using testing::set_kf;
using testing::set_method;

// Continuous-time spectrum of the estimator's observer block with the speed
// adaptation switched off (gamma = 0: w^ stays at the true speed), as s =
// log(z)/Ts in the synchronous frame.
std::vector<cd> frozen_speed_observer_spectrum(const InstanceSpec& spec, const DriveConfig& cfg,
                                               const OperatingPoint& op, double& omega_s) {
  InstanceSpec s = spec;
  key(s, "gamma") = 0;
  const CellMap c = make_cell_map(s, cfg, op, Analysis::estimator);
  const MapJacobian jac = map_jacobian(c, c.z0, c.omega_s0);
  const MatX M = analysed_matrix(c, jac.J.leftCols(c.lay.n), c.z0, nullptr);
  Eigen::EigenSolver<MatX> es(M, false);
  std::vector<cd> out;
  for (int k = 0; k < int(M.rows()); ++k) {
    const cd z = es.eigenvalues()[k];
    if (std::abs(z - 1.0) < 1e-12) continue;  // the frozen speed integrator
    out.push_back(std::log(z) / cfg.Ts);
  }
  omega_s = c.omega_s0;
  return out;
}

// Eigenvalues of the machine's complex 2x2 system (1)-(2) at speed w.
std::vector<cd> machine_poles(const Coeffs<double>& a, double w) {
  Eigen::Matrix2cd A;
  A << a.a1, cd(a.a2, -a.a3 * w), a.a6, cd(a.a5, w);
  Eigen::ComplexEigenSolver<Eigen::Matrix2cd> es(A, false);
  return {es.eigenvalues()[0], es.eigenvalues()[1]};
}

// Each expected eigenvalue has a computed one within tol (relative to its size).
void expect_same_spectrum(std::vector<cd> expected, std::vector<cd> got, double tol, const char* what) {
  ASSERT_EQ(expected.size(), got.size()) << what;
  for (const cd& e : expected) {
    auto it = std::min_element(got.begin(), got.end(), [&](cd x, cd y) { return std::abs(x - e) < std::abs(y - e); });
    EXPECT_LT(std::abs(*it - e), tol * std::max(1.0, std::abs(e))) << what << ": expected " << e << ", nearest " << *it;
    got.erase(it);
  }
}

// Kubota, Matsuse and Nakano (1993): the gain places the observer's poles at
// k times the machine's. The real 4x4 block in the synchronous frame has, for
// each complex pole p, the pair p - j w_s and conj(p) + j w_s.
TEST(GainDesign, KubotaObserverPolesAreKTimesTheMachinePoles) {
  for (double k : {1.5, 3.0}) {
    for (const OperatingPoint op : {OperatingPoint{0.05, -0.74}, OperatingPoint{0.5, 0.5}, OperatingPoint{-0.3, 0.2}}) {
      InstanceSpec spec = paper_instance();
      key(spec, "pole_factor") = k;
      set_gain(spec, GainDesign::kubota);
      DriveConfig cfg;
      double ws = 0;
      const std::vector<cd> got = frozen_speed_observer_spectrum(spec, cfg, op, ws);
      std::vector<cd> expected;
      for (const cd p : machine_poles(coefficients(spec.model_machine), op.speed)) {
        expected.push_back(k * p - cd(0, ws));
        expected.push_back(std::conj(k * p) + cd(0, ws));
      }
      expect_same_spectrum(expected, got, 1e-6, "kubota");
    }
  }
}

// The open-loop model (no correction) has the machine's own poles; the
// paper's (19)-(20) moves them.
TEST(GainDesign, ZeroGainHasTheMachinePolesAndPaperGainDoesNot) {
  const OperatingPoint op{0.25, -0.5};
  InstanceSpec spec = paper_instance();
  std::vector<cd> expected;
  double ws = 0;
  DriveConfig cfg;
  const std::vector<cd> paper = frozen_speed_observer_spectrum(spec, cfg, op, ws);
  set_gain(spec, GainDesign::zero);
  const std::vector<cd> zero = frozen_speed_observer_spectrum(spec, cfg, op, ws);
  for (const cd p : machine_poles(coefficients(spec.model_machine), op.speed)) {
    expected.push_back(p - cd(0, ws));
    expected.push_back(std::conj(p) + cd(0, ws));
  }
  expect_same_spectrum(expected, zero, 1e-6, "zero gain");
  double worst = 0;
  for (const cd& e : expected) {
    double nearest = 1e300;
    for (const cd& g : paper) nearest = std::min(nearest, std::abs(g - e));
    worst = std::max(worst, nearest);
  }
  EXPECT_GT(worst, 0.1) << "the paper's gain should move the poles";
}

// A design with k = 1 is no correction at all, bit for bit in the step.
TEST(GainDesign, KubotaWithUnitFactorIsTheOpenLoopModel) {
  InstanceSpec s = paper_instance();
  key(s, "pole_factor") = 1;
  start_at_operating_point(s, 0.3, -0.5, 0.02, 0.02);
  DriveConfig cfg;
  prepare(s, cfg.Ts);
  const long steps = 400;
  set_window(cfg, steps, 0.25);
  set_gain(s, GainDesign::kubota);
  Block<double> a = make_block<double>({s});
  run_block_of<FullOrderAfo>(a, cfg, 0, steps);
  set_gain(s, GainDesign::zero);
  Block<double> b = make_block<double>({s});
  run_block_of<FullOrderAfo>(b, cfg, 0, steps);
  EXPECT_NEAR(a.x.obs.omega, b.x.obs.omega, 1e-12);
  EXPECT_NEAR(a.x.obs.psi.a, b.x.obs.psi.a, 1e-12);
  EXPECT_NE(a.x.obs.omega, a.x.plant.omega);  // the run did something
}

// The regenerating band of low speed, rated regenerating torque: classical
// gains (19)-(20) and no correction are linearly unstable on its inner side,
// as Hinkkanen and Luomi (2004) say of the adaptive observer; an
// inverse-Gamma gain (lambda_s = -0.5 + j sgn(w^), lambda_R = -1, see
// kernels/README.md) is stable across it with exact parameters.
TEST(GainDesign, InverseGammaRotorGainIsStableInRegeneration) {
  const auto max_real = [](GainDesign d, double speed) {
    InstanceSpec spec = paper_instance();
    key(spec, "lambda_s") = -0.5;
    key(spec, "lambda_s_im") = 1;
    key(spec, "lambda_r") = -1;
    key(spec, "lambda_r_im") = 0;
    set_gain(spec, d);
    DriveConfig cfg;
    const LinearResult r = linearize(spec, cfg, {speed, -0.74});
    EXPECT_TRUE(r.equilibrium) << int(d) << " at " << speed;
    return r.max_real;
  };
  for (double w : {0.04, 0.06, 0.1, 0.15}) {
    EXPECT_GT(max_real(GainDesign::paper, w), 1e-3) << w;
    EXPECT_LT(max_real(GainDesign::inverse_gamma, w), -1e-3) << w;
  }
  for (double w : {0.035, 0.04}) EXPECT_GT(max_real(GainDesign::zero, w), 1e-3) << w;
  for (double w : {0.3, 0.6, 1.0}) EXPECT_LT(max_real(GainDesign::inverse_gamma, w), -1e-3) << w;
}

// The kernel's estimator (sensored drive, linearized one-sample map) at an
// operating point; k_c > 0 adds the speed law's k_c sgn(w^) s_omega term.
double estimator_max_real(GainDesign d, double speed, double torque, double k_c = 0) {
  InstanceSpec spec = paper_instance();
  key(spec, "k_c") = k_c;
  set_gain(spec, d);
  set_kf(spec, KfMode::sign_hat);
  DriveConfig cfg;
  const LinearResult r = linearize(spec, cfg, {speed, torque});
  EXPECT_TRUE(r.equilibrium) << int(d) << " at " << speed << ", " << torque;
  return r.max_real;
}

// The rotor speed at which the stator frequency is `ws` under this torque (|psi| = 1).
double speed_at_stator_frequency(double ws, double torque) {
  return ws - steady_state(paper_instance().plant_machine, 0.0, torque, 1.0).omega_s;
}

struct SimEnd {
  double speed_error;  // |w^ - w| at the end
  bool active;         // not frozen by the divergence guard
  Outcome outcome;
};

// The nonlinear drive started at its steady state with the speed estimate off
// by `speed_error`: sensored (the observer is the estimator) or sensorless.
SimEnd simulate(GainDesign d, double speed, double torque, double speed_error, double seconds, bool sensored) {
  InstanceSpec s = paper_instance();
  s.p.sensored = sensored ? 1 : 0;
  start_at_operating_point(s, speed, torque, 0, speed_error);
  set_gain(s, d);
  DriveConfig cfg;
  prepare(s, cfg.Ts);
  const long steps = long(seconds * 314.159 / cfg.Ts);
  set_window(cfg, steps, 0.25);
  Block<double> b = make_block<double>({s});
  run_block_of<FullOrderAfo>(b, cfg, 0, steps);
  return {std::fabs(b.x.obs.omega - b.x.plant.omega), lane_get(b.active, 0) != 0,
          lane_metrics(b, 0, cfg, steps, OutcomeThresholds{}).outcome};
}

// Hinkkanen and Luomi (2004): regenerating-mode operation stable with exact
// parameters. The reconstructed gain (kernels/README.md) with the classical
// law (21) is stable on the kernel's estimator across the low-speed
// regenerating range where the paper's gains are unstable, and at rated
// speed, except a narrow band just above the omega_s = 0 line (stator
// frequency below 0.009 p.u. at rated regenerating torque). Their paper's
// remedy, the current error's component parallel to the flux in the speed
// law, closes that band: here k_c s_omega with k_f = sgn(w^), a constant
// shift angle atan(0.2) = 11 degrees.
TEST(GainDesign, HinkkanenLuomiGainStabilizesLowSpeedRegeneration) {
  const double T = -0.74;
  for (double w : {0.04, 0.05, 0.07, 0.1, 0.15}) {
    EXPECT_GT(estimator_max_real(GainDesign::paper, w, T), 1e-3) << w;
    EXPECT_LT(estimator_max_real(GainDesign::hinkkanen_luomi, w, T), -1e-3) << w;
  }
  for (double w : {0.3, 0.6, 1.0}) EXPECT_LT(estimator_max_real(GainDesign::hinkkanen_luomi, w, T), -1e-3) << w;
  for (double ws : {0.002, 0.005}) {
    const double w = speed_at_stator_frequency(ws, T);
    EXPECT_GT(estimator_max_real(GainDesign::hinkkanen_luomi, w, T), 2e-4) << "the band, omega_s = " << ws;
    EXPECT_LT(estimator_max_real(GainDesign::hinkkanen_luomi, w, T, 0.2), 0.0) << "closed by k_c, omega_s = " << ws;
  }
  EXPECT_LT(estimator_max_real(GainDesign::hinkkanen_luomi, speed_at_stator_frequency(0.01, T), T), 0.0);
}

// The same claim on the nonlinear drive: from a 0.01 p.u. speed-estimate
// error in low-speed regeneration, the paper's gains lose the estimate
// (at 0.15 p.u., where their growth is slower, they settle 0.02 off) while
// both literature designs converge, as estimators (sensored) and in the
// sensorless closed loop.
TEST(GainDesign, LiteratureGainsHoldLowSpeedRegenerationInSimulation) {
  for (double w : {0.05, 0.1}) {
    const SimEnd paper = simulate(GainDesign::paper, w, -0.74, 0.01, 3.0, true);
    EXPECT_TRUE(!paper.active || paper.speed_error > 0.1) << w << ": " << paper.speed_error;
    EXPECT_NE(simulate(GainDesign::paper, w, -0.74, 0.01, 3.0, false).outcome, Outcome::converged) << w;
  }
  for (double w : {0.05, 0.1, 0.15}) {
    for (GainDesign d : {GainDesign::hinkkanen_luomi, GainDesign::sangwongwanich}) {
      const SimEnd est = simulate(d, w, -0.74, 0.01, 3.0, true);
      EXPECT_TRUE(est.active) << int(d) << " at " << w;
      EXPECT_LT(est.speed_error, 1e-3) << int(d) << " at " << w;
      EXPECT_EQ(simulate(d, w, -0.74, 0.01, 3.0, false).outcome, Outcome::converged) << int(d) << " at " << w;
    }
  }
}

// The reconstructed Routh-Hurwitz design (kernels/README.md): with exact
// parameters the adaptation loop's DC gain G(0) (linear_paper.h), whose sign
// is that of the characteristic polynomial's constant term, is positive at
// every operating point off the omega_s = 0 line, both torque signs, both
// speed signs; the paper's gains turn it negative in low-speed regeneration.
TEST(GainDesign, SangwongwanichKeepsTheAdaptationDcGainPositive) {
  InstanceSpec spec = paper_instance();
  prepare(spec, DriveConfig{}.Ts);
  const ObserverGains<double> gains = gains_of(spec);
  int points = 0;
  for (double T = -0.85; T <= 0.851; T += 0.05) {
    for (double w = -1.0; w <= 1.001; w += 0.01) {
      const EstimatorPoint p = exact_estimator_point(spec.plant_machine, w, T, 1.0, 1.0);
      if (std::fabs(p.omega_s) < 1e-3) continue;
      const double g = adaptation_tf(spec.p.model, gains, true, p, {0, 0}, GainDesign::sangwongwanich).real();
      EXPECT_GT(g, 0.0) << "w = " << w << ", T = " << T << ", omega_s = " << p.omega_s;
      ++points;
    }
  }
  EXPECT_GT(points, 6000);
  const EstimatorPoint regen = exact_estimator_point(spec.plant_machine, 0.1, -0.74, 1.0, 1.0);
  EXPECT_LT(adaptation_tf(spec.p.model, gains, true, regen, {0, 0}, GainDesign::paper).real(), 0.0);
}

// ... and so the regenerating mode stays stable including near zero stator
// frequency, on both sides of the line, where the paper's gains and the
// Hinkkanen-Luomi reconstruction are not; the nonlinear estimator converges
// there too, slowly (the DC gain grows with omega_s^2), where the
// reconstructed Hinkkanen-Luomi gain's error grows at its +4e-4.
TEST(GainDesign, SangwongwanichIsStableNearZeroStatorFrequency) {
  for (double T : {-0.74, -0.3}) {
    for (double ws : {-0.01, -0.005, -0.002, 0.002, 0.005, 0.01}) {
      const double w = speed_at_stator_frequency(ws, T);
      EXPECT_LT(estimator_max_real(GainDesign::sangwongwanich, w, T), 0.0) << "omega_s = " << ws << ", T = " << T;
    }
  }
  const double w = speed_at_stator_frequency(0.005, -0.74);
  EXPECT_GT(estimator_max_real(GainDesign::paper, w, -0.74), 1e-3);
  EXPECT_GT(estimator_max_real(GainDesign::hinkkanen_luomi, w, -0.74), 2e-4);
  const SimEnd sw = simulate(GainDesign::sangwongwanich, w, -0.74, 0.002, 40.0, true);
  const SimEnd hl = simulate(GainDesign::hinkkanen_luomi, w, -0.74, 0.002, 40.0, true);
  EXPECT_LT(sw.speed_error, 2e-4);
  EXPECT_GT(hl.speed_error, 2.5 * 0.002);  // grown from the initial 0.002 (0.0068 after 40 s)
}

// designed_gain_slope is the derivative of designed_gain in w^ (central
// differences; both branches of hinkkanen_luomi's schedule, both signs).
TEST(GainDesign, GainSlopeIsTheDerivativeOfTheGain) {
  InstanceSpec spec = paper_instance();
  prepare(spec, DriveConfig{}.Ts);
  const Coeffs<double>& a = spec.p.model;
  const ObserverGains<double> g = gains_of(spec);
  for (GainDesign d : {GainDesign::paper, GainDesign::kubota, GainDesign::hinkkanen_luomi, GainDesign::sangwongwanich}) {
    for (double w : {-1.2, -0.3, 0.05, 0.3, 0.9}) {
      const double h = 1e-6;
      const ComplexGain<double> p = designed_gain(d, a, g, w + h), m = designed_gain(d, a, g, w - h);
      const ComplexGain<double> dk = designed_gain_slope(d, a, g, w);
      EXPECT_NEAR(dk.k_i.a, (p.k_i.a - m.k_i.a) / (2 * h), 1e-6) << int(d) << " at " << w;
      EXPECT_NEAR(dk.k_i.b, (p.k_i.b - m.k_i.b) / (2 * h), 1e-6) << int(d) << " at " << w;
      EXPECT_NEAR(dk.k_psi.a, (p.k_psi.a - m.k_psi.a) / (2 * h), 1e-6) << int(d) << " at " << w;
      EXPECT_NEAR(dk.k_psi.b, (p.k_psi.b - m.k_psi.b) / (2 * h), 1e-6) << int(d) << " at " << w;
    }
  }
  // The schedule really falls above omega_lambda (0.5 p.u.): lambda' halves from 0.5 to 1 p.u.
  EXPECT_NEAR(designed_gain(GainDesign::hinkkanen_luomi, a, g, 1.0).k_i.a,
              0.5 * designed_gain(GainDesign::hinkkanen_luomi, a, g, 0.5).k_i.a, 1e-12);
  EXPECT_EQ(designed_gain(GainDesign::hinkkanen_luomi, a, g, 0.1).k_i.a,
            designed_gain(GainDesign::hinkkanen_luomi, a, g, 0.4).k_i.a);
}

// The designs' dual-number Jacobians equal central differences of the
// double kernel (the signs are constant away from w^ = 0, and hinkkanen_luomi's
// schedule is smooth away from |w^| = omega_lambda).
TEST(GainDesign, DualJacobianEqualsFiniteDifferences) {
  for (GainDesign d : {GainDesign::kubota, GainDesign::inverse_gamma, GainDesign::zero, GainDesign::hinkkanen_luomi,
                       GainDesign::sangwongwanich}) {
    InstanceSpec spec = paper_instance();
    key(spec, "lambda_s") = 0.2;
    key(spec, "lambda_s_im") = 0.3;
    key(spec, "lambda_r") = -0.5;
    key(spec, "lambda_r_im") = 0.1;
    set_gain(spec, d);
    DriveConfig cfg;
    // 0.8 p.u.: above omega_lambda, where hinkkanen_luomi's gain falls as 1/|w^|.
    for (const auto& [m, speed] : {std::pair{ObserverMethod::rk4, 0.2}, std::pair{ObserverMethod::exact_hold, 0.2},
                                   std::pair{ObserverMethod::rk4, -0.8}}) {
      set_method(spec, m);
      const CellMap c = make_cell_map(spec, cfg, {speed, -0.5}, Analysis::estimator);
      const MapJacobian jd = map_jacobian(c, c.z0, c.omega_s0);
      const int n = c.lay.n;
      for (int k = 0; k < n; ++k) {
        VecX zp = c.z0, zm = c.z0;
        const double h = 1e-6 * std::max(1.0, std::fabs(c.z0[k]));
        zp[k] += h, zm[k] -= h;
        const VecX fd = (map_value(c, zp, c.omega_s0) - map_value(c, zm, c.omega_s0)) / (2 * h);
        EXPECT_LT((fd - jd.J.col(k)).cwiseAbs().maxCoeff(), 1e-6 * std::max(1.0, jd.J.cwiseAbs().maxCoeff()))
            << "design " << int(d) << " method " << int(m) << " column " << k;
      }
    }
  }
}

// The continuous first-principles estimator matrix (kernels/linear_paper.h)
// carries the designed gains: its exponential is the kernel's sampled
// Jacobian, to the sampled-data effect at Table I's 150 us for the older
// designs, and within 0.01 for every design at Ts/8 (the large gains of the
// literature designs make the effect larger at 150 us: sangwongwanich at
// -0.8 p.u. moves a slow pair by 0.02, kernels/README.md). With a model
// error the current error is not zero at the equilibrium, so the gains' own
// slope in w^ (designed_gain_slope) enters; -0.8 p.u. is on the 1/|w^|
// branch of hinkkanen_luomi's schedule.
TEST(GainDesign, ContinuousEstimatorMatrixMatchesTheKernel) {
  const auto worst_distance = [](GainDesign d, double speed, double rs_error, double ts_divisor) {
    InstanceSpec spec = paper_instance();
    key(spec, "lambda_s") = -0.5;
    key(spec, "lambda_s_im") = 1;
    key(spec, "lambda_r") = -1;
    key(spec, "lambda_r_im") = 0;
    set_gain(spec, d);
    spec.model_machine.Rs *= rs_error;
    DriveConfig cfg;
    cfg.Ts /= ts_divisor;
    const OperatingPoint op{speed, -0.5};
    const LinearResult r = linearize(spec, cfg, op);
    EXPECT_TRUE(r.equilibrium);
    const CellMap c = make_cell_map(spec, cfg, op, Analysis::estimator);
    const FullOrderOptions oc = options_of(c.spec);
    const ObserverGains<double> gains = gains_of(c.spec);
    const EstimatorPoint ep = FullOrderLinear<ObserverKind::afo>::estimator_point(
        oc, gains, r.x, r.omega, r.omega_hat, r.omega_s, r.sign_arg, c.op.speed);
    const Eigen::MatrixXd A = estimator_matrix(c.spec.p.model, gains, true, oc, ep);
    Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
    double worst = 0;
    for (int k = 0; k < r.n_eig; ++k) {
      double nearest = 1e300;
      for (int m = 0; m < int(A.rows()); ++m) nearest = std::min(nearest, std::abs(es.eigenvalues()[m] - r.s[k]));
      worst = std::max(worst, nearest);
    }
    return worst;
  };
  for (GainDesign d : {GainDesign::kubota, GainDesign::inverse_gamma})
    EXPECT_LT(worst_distance(d, 0.3, 1.0, 1), 0.02) << "design " << int(d);
  for (GainDesign d : {GainDesign::kubota, GainDesign::inverse_gamma, GainDesign::hinkkanen_luomi,
                       GainDesign::sangwongwanich})
    for (const auto& [speed, rs_error] : {std::pair{0.3, 1.0}, std::pair{0.3, 1.2}, std::pair{-0.8, 1.2}})
      EXPECT_LT(worst_distance(d, speed, rs_error, 8), 0.01) << "design " << int(d) << " at " << speed << ", Rs x " << rs_error;
}

}  // namespace
}  // namespace imr

namespace imr {
namespace {

// Kubota's PI speed law (ObserverGains::gamma_p, FullOrderOptions::pi_law):
// the speed the drive is given at a sample is the integrator plus
// -gamma_p a3 times (21)'s bracket, and the integrator is (21) as before.
TEST(PiSpeedLaw, EstimateIsTheIntegratorPlusTheProportionalPart) {
  InstanceSpec s = paper_instance();
  key(s, "gamma_p") = 0.5;  // pi_law = gamma_p != 0
  prepare(s, DriveConfig{}.Ts);
  DriveConfig cfg;
  FullOrderOptions opt = options_of(s);
  const ObserverGains<double> gains = gains_of(s);
  ObserverState<double> o{};
  o.i = {0.6, 0.3};
  o.psi = {0.9, 0.2};
  o.omega = 0.4;
  o.k_f = 1;
  ObserverInputs<double> in{{0.5, 0.35}, {0, 0}, {0, 0}, 0.4, cfg.Ts, {0, 0}};
  const Estimate<double> e = FullOrderAfo::sample<double>(cfg, opt, s.p.model, gains, o, in);
  const double bracket = cross_error(Vec2<double>{0.1, -0.05}, o.psi);
  EXPECT_NEAR(e.omega, 0.4 - 0.5 * s.p.model.a3 * bracket, 1e-15);
  EXPECT_EQ(o.omega, 0.4);  // the integrator is the state
  opt.pi_law = false;  // the integral law with the same gains
  EXPECT_EQ(FullOrderAfo::sample<double>(cfg, opt, s.p.model, gains, o, in).omega, 0.4);
}

// With the proportional part, Kubota's design still holds motoring and keeps
// the low-speed regenerating band of the integral law (the band is the
// adaptation loop's DC gain, which a proportional part does not change).
TEST(PiSpeedLaw, KubotaWithPiHoldsMotoringAndKeepsTheRegeneratingBand) {
  auto estimator = [](double gamma_p, double w, double T) {
    InstanceSpec s = paper_instance();
    key(s, "gamma_p") = gamma_p;  // pi_law = gamma_p != 0
    set_gain(s, GainDesign::kubota);
    DriveConfig cfg;
    prepare(s, cfg.Ts);
    return linearize(s, cfg, OperatingPoint{w, T});
  };
  for (const auto& [w, T] : std::vector<std::pair<double, double>>{{0.3, 0.5}, {0.9, 0.5}, {0.5, -0.3}}) {
    EXPECT_LT(estimator(0.5, w, T).max_real, -0.01) << w << " " << T;
  }
  const LinearResult band = estimator(0.5, 0.1, -0.74), integral = estimator(0, 0.1, -0.74);
  EXPECT_GT(band.max_real, 1e-3);
  EXPECT_EQ(band.dc_sign, integral.dc_sign);
  EXPECT_LT(band.dc_sign, 0);
  // In simulation (sensorless, dynamometer), motoring converges.
  for (const auto& [w, T] : std::vector<std::pair<double, double>>{{0.3, 0.5}, {0.9, 0.5}}) {
    InstanceSpec s = paper_instance();
    key(s, "gamma_p") = 0.5;  // pi_law
    set_gain(s, GainDesign::kubota);
    start_at_operating_point(s, w, T, 0.02, 0.02);
    DriveConfig cfg;
    prepare(s, cfg.Ts);
    const long steps = long(300.0 / cfg.Ts);
    set_window(cfg, steps, 0.25);
    Block<double> b = make_block<double>({s});
    run_block_of<FullOrderAfo>(b, cfg, 0, steps);
    const LaneMetrics m = lane_metrics(b, 0, cfg, steps, OutcomeThresholds{});
    EXPECT_EQ(m.outcome, Outcome::converged) << w;
    EXPECT_LT(m.final_error, 1e-3) << w;
  }
}

}  // namespace
}  // namespace imr
