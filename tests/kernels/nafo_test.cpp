// The NAFO (48) is the AFO with leakage (23) at its equilibrium: with the
// working sign, omega^ = -gamma_N (i~ x psi^ + k_c k_f s_omega)/|psi^|^2 is
// the fixed point of dw^/dtau = -gamma a3 (i~ x psi^ + gamma1 w^ + k_c k_f
// s_omega) for gamma1 = |psi^|^2 / gamma_N, reached at once instead of at
// the adaptation's rate. The sensorless controller holds |psi^|^2 at its
// reference (1), so the two drives share their equilibrium exactly, and its
// speed bias: the leakage needs a current error, hence a speed error, that
// grows with the speed (kernels/README.md, "The NAFO").
#include <gtest/gtest.h>

#include <cmath>

#include "kernels/linear.h"

namespace imr {
namespace {

LinearResult closed_loop_point(bool nafo, double gamma1, double speed, double torque) {
  DriveConfig cfg;
  cfg.observer.kf = KfMode::sign_hat;
  InstanceSpec s = paper_instance();
  s.p.gains.k_c = 6;
  if (nafo) {
    cfg.observer.kind = ObserverKind::nafo;
    s.p.gains.gamma = 1;
  } else {
    s.p.gains.gamma1 = gamma1;
  }
  prepare(s, cfg.Ts);
  LinearOptions o;
  o.analysis = Analysis::closed_loop;
  return linearize(s, cfg, OperatingPoint{speed, torque}, o);
}

TEST(Nafo, SharesTheLeakyAfosEquilibriumAndItsBias) {
  for (double T : {0.0, 0.5, -0.5}) {
    // At 1 p.u. the bias is 0.031-0.033 p.u.; it passes 1 % between 0.3 and 0.6 p.u.
    double last = 0;
    for (double w : {0.1, 0.3, 0.6, 1.0}) {
      const LinearResult n = closed_loop_point(true, 0, w, T);
      const LinearResult a = closed_loop_point(false, 1.0, w, T);  // gamma1 = |psi^|^2 / gamma_N = 1
      const LinearResult c = closed_loop_point(false, 0.0, w, T);  // no leakage: no bias
      ASSERT_TRUE(n.equilibrium && a.equilibrium && c.equilibrium) << w << ", " << T;
      // The AFO integrates its law over the sample, the NAFO takes it at the
      // sample instant: they agree to the interpolated current's chord error.
      EXPECT_NEAR(n.speed_bias, a.speed_bias, 1e-4 * std::fabs(n.speed_bias)) << w << ", " << T;
      // Without leakage only the sampling's own bias is left (the chord of
      // the current's rotation over a sample, about (w Ts)^2 / 8 = 2.8e-4 at 1 p.u.).
      EXPECT_LT(std::fabs(c.speed_bias), 3e-4 * w * w) << w << ", " << T;
      EXPECT_GT(std::fabs(n.speed_bias), 10 * std::fabs(c.speed_bias)) << w << ", " << T;
      EXPECT_GT(std::fabs(n.speed_bias), last) << "the bias grows with the speed: " << w << ", " << T;
      last = std::fabs(n.speed_bias);
      if (w == 1.0) {  // braced: EXPECT_* is an if/else inside (-Wdangling-else)
        EXPECT_NEAR(n.speed_bias, -0.032, 0.0015) << T;
      }
    }
  }
}

}  // namespace
}  // namespace imr
