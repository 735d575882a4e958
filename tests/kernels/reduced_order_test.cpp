// kernels/reduced_order.h. On its own (no drive step): the analytic steady
// state is its equilibrium, the flux error has the poles the design places,
// SIMD and dual lanes equal the scalar, it converges from an error, and the
// stator-resistance adaptation removes what an Rs mismatch does to it. In
// the drive: the kernel's linearization shows the designed decay rate, the
// sensorless loop converges at low speed, holds the low-speed regeneration
// the classical AFO loses, and the adaptation removes the torque error of an
// Rs mismatch.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "kernels/linear.h"
#include "kernels/reduced_order.h"
#include "tests/kernels/closed_loop.h"
#include "tests/kernels/open_loop.h"

namespace imr {
namespace {

using testing::OpenLoop;
using testing::OpenLoopCase;
using cd = std::complex<double>;

const std::vector<double> kKeys{0.5, 0.2, 0.8, 0.3};  // lambda0, zeta, alpha_o, k_rs: the defaults

struct Point {
  double omega, torque;
};
// Motoring and regenerating, both directions, low and rated speed, no load.
const std::vector<Point> kPoints{{0.05, 0.75}, {0.05, -0.75}, {-0.05, 0.75}, {0.3, -0.5},  {-0.5, -0.75},
                                 {1.0, 0.75},  {1.0, -0.75},  {0.3, 0.0},   {-1.0, 0.0}, {0.02, -0.3}};

// The observer's state on the plant's steady state, as sample() leaves it.
ReducedOrderRsObserver::State<double> on_steady_state(const SteadyState<double>& ss, double Ts,
                                                      ReducedOrderRsObserver::Params<double>& p,
                                                      Estimate<double>& e) {
  using O = ReducedOrderRsObserver;
  const MachineParams<double> m = table1_pu();
  const Coeffs<double> mc = coefficients(m);
  p = O::params(m, kKeys.data(), Ts);
  O::State<double> x = O::start(mc, p, {ss.i, ss.psi, ss.omega, 0, 0});
  const double phi = ss.omega_s * Ts, sinc = phi == 0 ? 1 : std::sin(0.5 * phi) / (0.5 * phi);
  // What the previous sample held: the mean of the steady-state voltage over it.
  x.u_prev = testing::rotated(sinc * ss.u, -0.5 * phi);
  const ObserverInputs<double> in{ss.i, {0, 0}, {0, 0}, ss.omega, Ts, {0, 0}};
  e = O::sample<double>(DriveConfig{}, O::Options{}, mc, p, x, in);
  return x;
}

TEST(ReducedOrder, SteadyStateIsAnEquilibriumOfItsRightHandSide) {
  using O = ReducedOrderRsObserver;
  const Coeffs<double> mc = coefficients(table1_pu());
  // At a short sample the discretization is exact to rounding; at the
  // kernel's 150 us it is exact to (omega_s Ts)^2/24 of the back-EMF.
  for (const auto& [Ts, tol] : {std::pair{1e-4, 1e-8}, std::pair{0.0471238898038469, 1e-4}}) {
    for (const Point& pt : kPoints) {
      const SteadyState<double> ss = steady_state(table1_pu(), pt.omega, pt.torque, 1.0);
      O::Params<double> p;
      Estimate<double> e;
      const O::State<double> x = on_steady_state(ss, Ts, p, e);
      EXPECT_LT(std::sqrt(norm2(e.psi - ss.psi)), 1e-12);
      EXPECT_EQ(e.omega, pt.omega);
      // Over the coming sample: the mean voltage; the state advances along
      // the rotating steady state, w[k+1] = w[k] e^{j omega_s Ts}.
      const double phi = ss.omega_s * Ts, sinc = phi == 0 ? 1 : std::sin(0.5 * phi) / (0.5 * phi);
      const ObserverInputs<double> in{ss.i, testing::rotated(sinc * ss.u, 0.5 * phi), {0, 0}, ss.omega, Ts, {0, 0}};
      const O::State<double> d = O::rhs<double>(DriveConfig{}, O::Options{}, mc, p, x, in, e);
      const Vec2<double> along = (1 / Ts) * (testing::rotated(x.w, phi) - x.w);
      const std::string at = "Ts " + std::to_string(Ts) + " at " + std::to_string(pt.omega) + ", " + std::to_string(pt.torque);
      EXPECT_LT(std::sqrt(norm2(d.w - along)), tol * std::sqrt(norm2(x.w))) << at;
      EXPECT_LT(std::abs(d.omega), tol) << at;
      EXPECT_LT(std::abs(d.rs), tol) << at;
    }
  }
}

// With k1 = k2 the speed estimate drops out of the flux equation and the
// flux error is decoupled from the speed error: in the synchronous frame the
// linearized estimator has the poles of s^2 + 2 sigma s + omega_s^2, sigma =
// lambda0 R_R/L_M + zeta |w|, and -alpha_o for the speed (the authors'
// design statement; motulator docs, "Sensorless case").
TEST(ReducedOrder, LinearizedEstimatorHasTheDesignedPoles) {
  using O = ReducedOrderObserver;
  const MachineParams<double> m = table1_pu();
  const Coeffs<double> mc = coefficients(m);
  const O::Params<double> p = O::params(m, kKeys.data(), 0.0471238898038469);
  for (const Point& pt : kPoints) {
    const SteadyState<double> ss = steady_state(m, pt.omega, pt.torque, 1.0);
    // The continuous voltage model on the steady state, held exactly.
    O::State<double> x0{ss.psi + p.c_l * ss.i, pt.omega, m.Rs, ss.i, ss.u,
                        p.k_v * (ss.u - m.Rs * ss.i) - p.c_l * (ss.omega_s * j(ss.i)), ss.i};
    const ObserverInputs<double> in{ss.i, ss.u, ss.u, pt.omega, p.h, {0, 0}};
    auto f = [&](const Eigen::Vector3d& z) {
      O::State<double> x = x0;
      x.w = x0.w + Vec2<double>{z[0], z[1]};
      x.omega = pt.omega + z[2];
      const O::State<double> d = O::rhs<double>(DriveConfig{}, O::Options{}, mc, p, x, in, Estimate<double>{});
      const Vec2<double> dsync = d.w - ss.omega_s * j(x.w);  // psi^ - psi in the synchronous frame
      return Eigen::Vector3d(dsync.a, dsync.b, d.omega);
    };
    Eigen::Matrix3d J;
    for (int c = 0; c < 3; ++c) {
      Eigen::Vector3d dz = Eigen::Vector3d::Zero();
      dz[c] = 1e-6;
      J.col(c) = (f(dz) - f(-dz)) / 2e-6;
    }
    const double sigma = p.lam0 + p.zeta * std::abs(pt.omega), ws = ss.omega_s;
    const cd root = std::sqrt(cd(sigma * sigma - ws * ws));
    std::vector<cd> expected{-sigma + root, -sigma - root, -p.alpha_o};
    Eigen::EigenSolver<Eigen::Matrix3d> es(J, false);
    for (int k = 0; k < 3; ++k) {
      const cd ev = es.eigenvalues()[k];
      double best = 1e9;
      for (const cd& x : expected) best = std::min(best, std::abs(ev - x));
      EXPECT_LT(best, 1e-6) << "at " << pt.omega << ", " << pt.torque << ": eigenvalue " << ev;
    }
  }
}

std::vector<OpenLoopCase> error_cases() {
  return {{0.05, -0.75, 0, 0.05, 0.05}, {0.1, 0.75, 0, 0.05, 0.05},  {-0.3, 0.5, 0, -0.05, 0.05},
          {0.5, 0.5, 0, 0.05, -0.05},   {1.0, -0.5, 0, 0.05, 0.05},  {-0.05, 0.75, 0, 0.05, 0.05},
          {0.3, -0.75, 0, -0.05, 0.05}, {-1.0, -0.75, 0, 0.05, 0.05}};
}

TEST(ReducedOrder, ConvergesFromAnEstimationErrorWithExactParameters) {
  OpenLoop<ReducedOrderObserver, Simd<double, 8>> ol(error_cases(), kKeys);
  ol.run(0, long(600 / ol.h));
  for (int l = 0; l < 8; ++l) {
    EXPECT_LT(std::abs(ol.speed_error(l)), 2e-4) << "case " << l;
    EXPECT_LT(ol.flux_error(l), 2e-3) << "case " << l;
  }
}

template <class O, class L, class S>
void expect_lanes_equal_scalar(const std::vector<OpenLoopCase>& cases, long steps, const char* what) {
  SCOPED_TRACE(what);
  OpenLoop<O, L> wide(cases, kKeys);
  wide.run(0, steps);
  for (int l = 0; l < width_v<L>; ++l) {
    OpenLoop<O, S> one({cases[std::size_t(l) % cases.size()]}, kKeys);
    one.run(0, steps);
    const auto a = get_lane(wide.x, l), b = get_lane(one.x, 0);
    int e = 0;
    for_each_leaf([&](const double& x, const double& y) { EXPECT_EQ(x, y) << "lane " << l << " element " << e++; }, a, b);
    EXPECT_EQ(get_lane(wide.est, l).omega, get_lane(one.est, 0).omega) << "lane " << l;
  }
}

TEST(ReducedOrder, SimdAndDualLanesEqualScalar) {
  std::vector<OpenLoopCase> cases = error_cases();
  for (OpenLoopCase& c : cases) c.rs_error = 0.2;
  expect_lanes_equal_scalar<ReducedOrderRsObserver, Simd<double, 8>, double>(cases, 3000, "double x8");
  expect_lanes_equal_scalar<ReducedOrderRsObserver, Simd<float, 16>, float>(cases, 3000, "float x16");
  expect_lanes_equal_scalar<ReducedOrderObserver, Simd<double, 16>, double>(cases, 3000, "double x16, Rs fixed");
  expect_lanes_equal_scalar<ReducedOrderRsObserver, Dual<3>, double>(cases, 3000, "Dual<3>");
}

// An Rs error biases the voltage model: with the plant held on its operating
// point the estimated flux settles off by several percent. The adaptation
// (README: its law and its sign, ours) finds Rs and removes the error, in
// motoring and in regeneration, for too large and too small an Rs.
TEST(ReducedOrder, RsAdaptationRemovesTheErrorOfAnRsMismatch) {
  const std::vector<OpenLoopCase> cases{{0.1, 0.5, 0.2},    {0.1, -0.5, 0.2},  {0.05, -0.75, -0.2}, {-0.2, 0.5, 0.2},
                                        {-0.2, -0.5, -0.2}, {0.3, 0.75, -0.2}, {0.05, 0.75, 0.2},   {-0.1, 0.75, -0.2}};
  const long steps = long(8000 / 0.0471238898038469);
  OpenLoop<ReducedOrderObserver, Simd<double, 8>> fixed(cases, kKeys);
  OpenLoop<ReducedOrderRsObserver, Simd<double, 8>> adapted(cases, kKeys);
  fixed.run(0, steps);
  adapted.run(0, steps);
  const double rs = table1_pu().Rs;
  for (int l = 0; l < 8; ++l) {
    EXPECT_GT(fixed.flux_error(l), 0.01) << "case " << l;
    EXPECT_LT(adapted.flux_error(l), 1e-3) << "case " << l;
    EXPECT_NEAR(get_lane(adapted.x, l).rs, rs, 0.005 * rs) << "case " << l;
    EXPECT_LT(std::abs(adapted.speed_error(l)), 1e-4) << "case " << l;
  }
}

// The limit of the gain (README): in regeneration at 0.5 p.u. and rated
// torque the Rs loop oscillates with growing amplitude at k_rs = 1 and
// converges at the default 0.3.
TEST(ReducedOrder, RsAdaptationGainAboveTheLimitOscillatesInRegeneration) {
  const std::vector<OpenLoopCase> cases{{0.5, -0.75, 0.1}};
  const long steps = long(1500 / 0.0471238898038469);
  OpenLoop<ReducedOrderRsObserver, double> slow(cases, kKeys), fast(cases, {0.5, 0.2, 0.8, 1.0});
  slow.run(0, steps);
  fast.run(0, steps);
  const double rs = table1_pu().Rs;
  EXPECT_NEAR(slow.x.rs, rs, 0.01 * rs);
  EXPECT_GT(std::abs(fast.x.rs - rs), 0.5 * rs);
}

// Through the generic path and the dual-number lane: the kernel's sampled
// estimator (sensored drive) decays at the designed rate sigma wherever
// omega_s > sigma (the flux error's pair is -sigma +- j sqrt(omega_s^2 -
// sigma^2)), in the regenerating band where the classical AFO is unstable.
TEST(ReducedOrder, SampledEstimatorDecaysAtTheDesignedRate) {
  for (const Point& pt : std::vector<Point>{{0.05, -0.74}, {0.1, -0.74}, {0.15, -0.74}, {0.3, -0.74},
                                            {-0.07, 0.74}, {1.0, -0.5}}) {
    DriveConfig cfg;
    InstanceSpec s = paper_instance();
    s.observer = observer_index(ReducedOrderObserver::name);
    s.observer_keys = default_keys<ReducedOrderObserver>();
    const LinearResult r = linearize(s, cfg, {pt.omega, pt.torque});
    const double sigma = 0.5 * table1_pu().Rr / table1_pu().Lr + 0.2 * std::abs(pt.omega);
    EXPECT_EQ(r.cls, LinearClass::stable) << pt.omega << ", " << pt.torque;
    EXPECT_NEAR(r.max_real, -sigma, 0.01 * sigma) << pt.omega << ", " << pt.torque;
    EXPECT_LT(std::abs(r.speed_bias), 1e-4) << pt.omega << ", " << pt.torque;
    if (std::abs(pt.omega) < 0.2) {
      DriveConfig afo;
      EXPECT_EQ(linearize(paper_instance(), afo, {pt.omega, pt.torque}).cls, LinearClass::unstable) << pt.omega;
    }
  }
}

TEST(ReducedOrder, SensorlessDriveConvergesAtLowSpeedLoaded) {
  const std::vector<testing::ClosedLoopCase> cases{{0.05, 0.75}, {0.1, 0.5}, {-0.05, -0.75}, {-0.1, -0.5},
                                                   {0.02, 0.75}, {0.3, 0.75}};
  const std::vector<LaneMetrics> m = testing::closed_loop<ReducedOrderObserver>(cases, {0.5, 0.2, 0.8}, 628);
  for (std::size_t k = 0; k < cases.size(); ++k) {
    EXPECT_EQ(m[k].outcome, Outcome::converged) << "case " << k;
    EXPECT_LT(std::abs(m[k].speed_err_mean), 1e-4) << "case " << k;
    EXPECT_LT(std::abs(m[k].te_mean - cases[k].torque), 1e-3) << "case " << k;
  }
}

// The regenerating low-speed band of the paper's Section V (0.05 p.u., rated
// load and a little above the omega_s = 0 line): the classical AFO loses it
// with exact parameters, the reduced-order observer holds it (Hinkkanen et
// al.'s claim: stable everywhere but at zero frequency).
TEST(ReducedOrder, SensorlessDriveHoldsLowSpeedRegenerationWhereTheClassicalAfoIsLost) {
  const std::vector<testing::ClosedLoopCase> cases{{0.05, -0.75}, {0.1, -0.75}, {0.15, -0.75}, {-0.05, 0.75}};
  const std::vector<LaneMetrics> afo = testing::closed_loop<FullOrderAfo>(cases, {}, 628);
  const std::vector<LaneMetrics> ro = testing::closed_loop<ReducedOrderObserver>(cases, {0.5, 0.2, 0.8}, 628);
  for (std::size_t k = 0; k < cases.size(); ++k) {
    EXPECT_TRUE(is_unstable(afo[k].outcome)) << "case " << k;
    EXPECT_EQ(ro[k].outcome, Outcome::converged) << "case " << k;
    EXPECT_LT(std::abs(ro[k].speed_err_mean), 1e-4) << "case " << k;
  }
}

// With the model's Rs 20 % off the drive delivers 3-14 % less or more torque
// than commanded at low speed (the flux estimate is off); the adaptation finds
// Rs and removes it, motoring and regenerating.
TEST(ReducedOrder, RsAdaptationRemovesTheLowSpeedTorqueErrorOfAnRsMismatch) {
  const std::vector<testing::ClosedLoopCase> cases{{0.05, 0.75, 0.2},  {0.05, -0.75, 0.2},  {0.1, 0.5, -0.2},
                                                   {-0.1, -0.5, 0.2},  {0.05, 0.75, -0.2},  {0.1, -0.75, -0.2},
                                                   {-0.05, -0.75, 0.2}, {0.2, 0.75, 0.2}};
  const std::vector<LaneMetrics> fixed = testing::closed_loop<ReducedOrderObserver>(cases, {0.5, 0.2, 0.8}, 1500);
  const std::vector<LaneMetrics> adapted = testing::closed_loop<ReducedOrderRsObserver>(cases, kKeys, 1500);
  for (std::size_t k = 0; k < cases.size(); ++k) {
    EXPECT_GT(std::abs(fixed[k].te_mean - cases[k].torque), 0.025) << "case " << k;
    EXPECT_LT(std::abs(adapted[k].te_mean - cases[k].torque), 0.002) << "case " << k;
    EXPECT_LT(std::abs(adapted[k].flux_angle_err), 0.002) << "case " << k;
    EXPECT_EQ(adapted[k].outcome, Outcome::converged) << "case " << k;
  }
}

}  // namespace
}  // namespace imr
