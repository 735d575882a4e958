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
#include "tests/kernels/paper_keys.h"

namespace imr {
namespace {

using testing::key;

LinearResult closed_loop_point(bool nafo, double gamma1, double speed, double torque) {
  DriveConfig cfg;
  InstanceSpec s = paper_instance();
  testing::set_kf(s, KfMode::sign_hat);
  key(s, "k_c") = 6;
  if (nafo) {
    testing::set_kind(s, ObserverKind::nafo);
    key(s, "gamma") = 1;
  } else {
    key(s, "gamma1") = gamma1;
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

// Table III's reversal (1 -> -1 p.u. in 1 s, unloaded) loses the NAFO as it
// brakes through low speed (studies/table3_reversal.toml: frozen at 2.53 s,
// the speed reference passing zero at 2.5 s). In speed mode the NAFO's
// sensorless loop with Remark 4's speed filter at Table II's 1/T_i = 0.01 has
// an unstable slow oscillation from about 0.08 to 0.33 p.u. at every torque
// (max Re(s) +0.003 to +0.010 per p.u. time); the robust AFO is stable there.
// None of the paper's other filters holds both ends: unfiltered, on s_omega
// (0.054) or on the speed at the simulation's 0.184 the loop is unstable at
// 1 p.u. (kernels/README.md, "The NAFO").
enum class NafoFilter { table2_speed, simulation_speed, laboratory_s_omega, none };
LinearResult speed_mode_point(bool nafo, double speed, double torque, NafoFilter f = NafoFilter::table2_speed) {
  DriveConfig cfg;
  cfg.mode = ControlMode::speed;
  InstanceSpec s = paper_instance();
  testing::set_kf(s, KfMode::sign_hat);
  key(s, "k_c") = 6;
  const double a3 = coefficients(table1_pu()).a3;
  double& bw = key(s, "filter_bandwidth");
  if (nafo) {
    testing::set_kind(s, ObserverKind::nafo);
    key(s, "gamma") = 1;
    switch (f) {
      case NafoFilter::table2_speed: testing::set_filter(s, FilterPlace::speed), bw = 0.01; break;
      case NafoFilter::simulation_speed: testing::set_filter(s, FilterPlace::speed), bw = 1 / a3; break;
      case NafoFilter::laboratory_s_omega: testing::set_filter(s, FilterPlace::s_omega), bw = 0.01 * a3; break;
      case NafoFilter::none: testing::set_filter(s, FilterPlace::none); break;
    }
  } else {
    testing::set_filter(s, FilterPlace::s_omega);
    bw = 0.01 * a3;
  }
  prepare(s, cfg.Ts);
  LinearOptions o;
  o.analysis = Analysis::closed_loop;
  return linearize(s, cfg, OperatingPoint{speed, torque}, o);
}

TEST(Nafo, SpeedFilteredLoopIsUnstableAtLowSpeedWhichTheReversalCrosses) {
  double worst = -1;
  for (double T : {-0.4, 0.0, 0.4})
    for (double w : {0.1, 0.2, 0.3}) {
      const LinearResult n = speed_mode_point(true, w, T), a = speed_mode_point(false, w, T);
      ASSERT_TRUE(n.equilibrium && a.equilibrium) << w << ", " << T;
      EXPECT_EQ(n.cls, LinearClass::unstable) << w << ", " << T << ": " << n.max_real;
      EXPECT_LT(a.max_real, -0.01) << w << ", " << T;
      worst = std::max(worst, n.max_real);
      if (T == -0.4) {  // braced: EXPECT_* is an if/else inside
        // A slow oscillation, well below the observer's own modes.
        EXPECT_GT(n.least_damping_freq, 0.1) << w;
        EXPECT_LT(n.least_damping_freq, 0.3) << w;
      }
    }
  EXPECT_GT(worst, 0.008);
  for (double w : {0.5, 1.0}) EXPECT_LT(speed_mode_point(true, w, -0.4).max_real, -0.03) << w;
  // The paper's other filters: stable at low speed or not, lost at 1 p.u.
  for (NafoFilter f : {NafoFilter::none, NafoFilter::laboratory_s_omega, NafoFilter::simulation_speed}) {
    EXPECT_GT(speed_mode_point(true, 1.0, -0.4, f).max_real, 0.03) << int(f);
    EXPECT_LT(speed_mode_point(false, 1.0, -0.4).max_real, -0.03);
  }
  EXPECT_LT(speed_mode_point(true, 0.2, -0.4, NafoFilter::none).max_real, -0.03);
}

}  // namespace
}  // namespace imr
