// kernels/mras.h. On its own (no drive step): the analytic steady state is
// its equilibrium, it converges from a speed error, its filters keep a
// current offset from winding the reference model up, and SIMD lanes equal
// scalar. In the drive: the sensorless loop converges at low speed.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "kernels/mras.h"
#include "tests/kernels/closed_loop.h"
#include "tests/kernels/open_loop.h"

namespace imr {
namespace {

using testing::OpenLoop;
using testing::OpenLoopCase;

const std::vector<double> kKeys{0.02, 0.4, 0.04};  // omega_c, kp, ki

TEST(Mras, SteadyStateIsAnEquilibriumOfItsRightHandSide) {
  using O = MrasObserver;
  const MachineParams<double> m = table1_pu();
  const Coeffs<double> mc = coefficients(m);
  for (double wc : {0.02, 0.2}) {
    const std::vector<double> keys{wc, 0.4, 0.04};
    const O::Params<double> p = O::params(m, keys.data(), 0.0471238898038469);
    for (double w : {0.05, -0.05, 0.3, -1.0, 1.0})
      for (double t : {0.75, -0.75, 0.0}) {
        const SteadyState<double> ss = steady_state(m, w, t, 1.0);
        O::State<double> x = O::start(mc, p, {ss.i, ss.psi, w, 0, 0});
        const ObserverInputs<double> in{ss.i, ss.u, ss.u, w, p.kp, {0, 0}};
        const Estimate<double> e = O::sample<double>(DriveConfig{}, O::Options{}, mc, p, x, in);
        const std::string at = std::to_string(w) + ", " + std::to_string(t) + ", omega_c " + std::to_string(wc);
        EXPECT_NEAR(e.omega, w, 1e-14) << at;
        EXPECT_LT(std::sqrt(norm2(e.psi - ss.psi)), 1e-14) << at;
        const O::State<double> d = O::rhs<double>(DriveConfig{}, O::Options{}, mc, p, x, in, e);
        // Every flux turns at omega_s; the speed integrator stands still.
        EXPECT_LT(std::sqrt(norm2(d.w - ss.omega_s * j(x.w))), 1e-13) << at;
        EXPECT_LT(std::sqrt(norm2(d.psi - ss.omega_s * j(x.psi))), 1e-13) << at;
        EXPECT_LT(std::sqrt(norm2(d.y - ss.omega_s * j(x.y))), 1e-13) << at;
        EXPECT_LT(std::abs(d.xi), 1e-14) << at;
      }
  }
}

std::vector<OpenLoopCase> error_cases() {
  return {{0.5, 0.5, 0, 0.05},   {0.1, 0.5, 0, 0.05},  {-0.3, 0.5, 0, -0.05}, {0.05, -0.75, 0, 0.02},
          {1.0, -0.5, 0, 0.05},  {-1.0, 0.75, 0, 0.05}, {0.2, -0.75, 0, 0.02}, {-0.1, -0.5, 0, -0.02}};
}

TEST(Mras, ConvergesFromASpeedErrorWithExactParameters) {
  OpenLoop<MrasObserver, Simd<double, 8>> ol(error_cases(), kKeys);
  ol.run(0, long(1000 / ol.h));
  // Holding i[k] over the sample lags the current model by about
  // omega_s Ts / 2 at the sample instant (README): 0.024 rad at 1 p.u.
  for (int l = 0; l < 8; ++l) {
    EXPECT_LT(std::abs(ol.speed_error(l)), 6e-4) << "case " << l;
    EXPECT_LT(ol.flux_error(l), 0.8 * std::abs(ol.ss[l].omega_s) * ol.h + 1e-3) << "case " << l;
  }
}

TEST(Mras, SimdLanesEqualScalar) {
  std::vector<OpenLoopCase> cases = error_cases();
  for (OpenLoopCase& c : cases) c.rs_error = 0.1;
  for (int l = 0; l < 8; ++l) {
    OpenLoop<MrasObserver, Simd<double, 8>> wide(cases, kKeys);
    OpenLoop<MrasObserver, double> one({cases[std::size_t(l)]}, kKeys);
    OpenLoop<MrasObserver, Simd<float, 16>> widef(cases, kKeys);
    OpenLoop<MrasObserver, float> onef({cases[std::size_t(l)]}, kKeys);
    wide.run(0, 2000);
    one.run(0, 2000);
    widef.run(0, 2000);
    onef.run(0, 2000);
    const auto a = get_lane(wide.x, l), b = get_lane(one.x, 0);
    const auto af = get_lane(widef.x, l), bf = get_lane(onef.x, 0);
    int e = 0;
    for_each_leaf(
        [&](const double& x, const double& y, const double& xf, const double& yf) {
          EXPECT_EQ(x, y) << "lane " << l << " element " << e;
          EXPECT_EQ(xf, yf) << "float lane " << l << " element " << e;
          ++e;
        },
        a, b, af, bf);
  }
}

// Why Schauder filters: a DC offset in the measured current is integrated by
// a pure voltage model without bound (here at Rs |offset| Lr/Lm, 8e-4 per
// p.u. time). With the low-pass / high-pass pair the reference flux settles
// and the speed estimate stays usable.
TEST(Mras, FiltersKeepACurrentOffsetFromWindingUpTheReferenceModel) {
  struct Drift {
    double growth, flux1, flux2, speed_error;
  };
  auto run = [](double wc) {
    OpenLoop<MrasObserver, double> ol({{0.5, 0.5}}, {wc, 0.4, 0.04});
    ol.i_offset = {0.02, -0.01};
    const long n = long(1000 / ol.h);
    auto reference_flux = [&] { return std::sqrt(norm2(ol.x.w - ol.p.c_l * (ol.plant.i + ol.i_offset))); };
    ol.run(0, n);
    const double f1 = reference_flux();
    ol.run(n, n);
    return Drift{reference_flux() - f1, f1, reference_flux(), std::abs(ol.speed_error(0))};
  };
  const Drift pure = run(0.0), filtered = run(0.02);
  EXPECT_GT(pure.growth, 0.5);
  // Filtered: the offset leaves a DC flux of Rs |offset| Lr/Lm / omega_c
  // (0.04), seen as a ripple on the magnitude, not a drift.
  EXPECT_LT(filtered.flux1, 1.06);
  EXPECT_LT(filtered.flux2, 1.06);
  EXPECT_LT(filtered.speed_error, 0.02);
}

TEST(Mras, SensorlessDriveConvergesAtLowSpeed) {
  const std::vector<testing::ClosedLoopCase> cases{{0.05, 0.75}, {0.1, 0.5},   {-0.05, -0.75}, {0.05, -0.75},
                                                   {0.1, -0.75}, {0.3, -0.5}, {-0.2, 0.5}};
  const std::vector<LaneMetrics> m = testing::closed_loop<MrasObserver>(cases, kKeys, 628);
  for (std::size_t k = 0; k < cases.size(); ++k) {
    EXPECT_EQ(m[k].outcome, Outcome::converged) << "case " << k;
    EXPECT_LT(std::abs(m[k].speed_err_mean), 2e-4) << "case " << k;
    EXPECT_LT(std::abs(m[k].te_mean - cases[k].torque), 0.005) << "case " << k;
  }
}

}  // namespace
}  // namespace imr
