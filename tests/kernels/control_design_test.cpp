// The per-unit system from a nameplate (kernels/per_unit.h) against Table I's
// own numbers, and the controller design rule (kernels/control_design.h)
// against Table II and against what it says each loop does, checked on the
// loops simulated here without the kernels' controller.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "kernels/control_design.h"
#include "kernels/instance.h"
#include "kernels/per_unit.h"

namespace imr {
namespace {

constexpr double kTs = 150e-6 * 2 * 3.14159265358979323846 * 50;  // 150 us in p.u. time

Nameplate table1_nameplate() { return {400, 11, 50, 5500, 1430, 2}; }

TEST(PerUnit, Table1NameplateGivesTheTablesReferences) {
  const PerUnitBase b = per_unit_base(table1_nameplate());
  EXPECT_NEAR(b.current, 19.05, 0.01);      // "I_b = I_n sqrt(3): 19 A"
  EXPECT_NEAR(b.power, 7621, 1);            // "P_b: 7.6 kW"
  EXPECT_NEAR(b.impedance, 400 / 19.053, 1e-3);
  EXPECT_NEAR(b.speed_rpm, 1500, 1e-9);
  EXPECT_NEAR(b.torque, 7621.0 * 2 / (2 * 3.14159265358979323846 * 50), 0.1);
  const RatedPoint r = rated_point(table1_nameplate(), b);
  EXPECT_NEAR(r.speed, 1430.0 / 1500, 1e-12);
  EXPECT_NEAR(r.torque, 0.757, 0.001);  // the paper's "nominal torque is about 0.74 p.u."
}

TEST(PerUnit, PolePairsFromTheRatedSpeed) {
  EXPECT_EQ(pole_pairs_of(50, 1430), 2);
  EXPECT_EQ(pole_pairs_of(50, 2900), 1);
  EXPECT_EQ(pole_pairs_of(60, 1160), 3);
  EXPECT_EQ(pole_pairs_of(50, 3000), 0);  // not below synchronous
  EXPECT_EQ(pole_pairs_of(50, 0), 0);
}

TEST(PerUnit, InertiaIsTheMechanicalTimeConstantTimesOmegaB) {
  // J_pu = omega_b T_M with T_M = J omega_mb^2 / P_b (the time to rated
  // speed at base torque).
  const Nameplate n = table1_nameplate();
  const PerUnitBase b = per_unit_base(n);
  const double j = 0.05;
  const double omega_mb = b.omega / n.pole_pairs;
  const double t_m = j * omega_mb / b.torque;
  EXPECT_NEAR(inertia_pu(j, b, n.pole_pairs), b.omega * t_m, 1e-9);
}

TEST(ControlDesign, Table1MachineGetsTableIIBackWithinTwelvePercent) {
  const MachineParams<double> m = table1_pu();
  const ControllerParams<double> d = designed_control(m, kTs, kPaperTorqueLimit, 1.0);
  const ControllerParams<double> t = paper_control(m);
  const auto near = [](double got, double want) { EXPECT_NEAR(got / want, 1.0, 0.12) << got << " vs " << want; };
  for (auto [g, w] : {std::pair{d.x12, t.x12}, {d.x22, t.x22}, {d.flux, t.flux}, {d.speed, t.speed}}) {
    near(g.kp, w.kp);
    near(g.ki, w.ki);
    EXPECT_EQ(g.limit, w.limit);
  }
}

// The decoupled inner loop, x[k+1] = e x[k] + (1 - e) m[k] with e =
// exp(-Ts/T_v), under the designed PI (state x and the integrator): its fast
// pole sits at the rule's bandwidth, its slow one where the integral zero
// puts it (omega_z kp/(1 + kp)), for Table I's machine and one with twice
// the stator resistance (a faster current loop, so a smaller gain).
TEST(ControlDesign, InnerLoopPolesSitAtTheRulesBandwidths) {
  for (double rs_scale : {1.0, 2.0}) {
    MachineParams<double> m = table1_pu();
    m.Rs *= rs_scale;
    const ControllerParams<double> d = designed_control(m, kTs, kPaperTorqueLimit, 1.0);
    const Coeffs<double> c = coefficients(m);
    const double e = std::exp(kTs * (c.a1 + c.a5));
    // [x, integ]' = A [x, integ] for a zero reference.
    const double a11 = e - (1 - e) * d.x12.kp, a12 = 1 - e, a21 = -d.x12.ki, a22 = 1;
    const double tr = a11 + a22, det = a11 * a22 - a12 * a21, disc = tr * tr / 4 - det;
    ASSERT_GT(disc, 0);
    const double fast = tr / 2 - std::sqrt(disc), slow = tr / 2 + std::sqrt(disc);
    const double w_i = designed_bandwidths(kTs).inner;
    EXPECT_NEAR(-std::log(fast) / kTs / w_i, 1.0, 0.06) << "Rs x" << rs_scale;
    const double w_slow = w_i / 16 * d.x12.kp / (1 + d.x12.kp);
    EXPECT_NEAR(-std::log(slow) / kTs / w_slow, 1.0, 0.1) << "Rs x" << rs_scale;
  }
}

// The speed loop on the integrator plant J domega = (Lm/Lr) x12 (x12
// following its reference at once), the PI taken in continuous time: the
// open loop crosses 1 at 1.07 times the rule's speed bandwidth (the zero at
// omega_n/2.5 adds sqrt(1 + 0.4^2) there), with a phase margin of 69 degrees.
TEST(ControlDesign, SpeedLoopCrossesOverAtItsBandwidthWithItsPhaseMargin) {
  for (double j : {62.83, 11.2}) {  // Table I's inertia, a small machine's (studies/my_motor.toml)
    MachineParams<double> m = table1_pu();
    m.J = j;
    const ControllerParams<double> d = designed_control(m, kTs, kPaperTorqueLimit, 1.0);
    const double ki = d.speed.ki / kTs;  // per p.u. time
    const auto open_loop = [&](double w) {
      return std::complex<double>(d.speed.kp, -ki / w) * (m.Lm / m.Lr) / std::complex<double>(0, m.J * w);
    };
    double lo = 1e-4, hi = 10;
    for (int k = 0; k < 100; ++k) {
      const double mid = std::sqrt(lo * hi);
      (std::abs(open_loop(mid)) > 1 ? lo : hi) = mid;
    }
    const double w_c = lo, margin = 180 + std::arg(open_loop(w_c)) * 180 / 3.14159265358979323846;
    EXPECT_NEAR(w_c / designed_bandwidths(kTs).speed, 1.07, 0.02) << "J " << j;
    EXPECT_NEAR(margin, 69.5, 1) << "J " << j;
  }
}

TEST(ControlDesign, RatedFluxNeedsTheRatedVoltage) {
  const MachineParams<double> m = table1_pu();
  const RatedPoint r = rated_point(table1_nameplate(), per_unit_base(table1_nameplate()));
  const double psi_sq = rated_flux_sq(m, r.speed, r.torque);
  EXPECT_NEAR(psi_sq, 0.88, 0.01);  // the paper runs 0.9 to 1.0
  const SteadyState<double> s = steady_state(m, r.speed, r.torque, psi_sq);
  EXPECT_NEAR(std::hypot(s.u.a, s.u.b), 1.0, 1e-9);
  // Above it the voltage is higher (the upper root).
  const SteadyState<double> above = steady_state(m, r.speed, r.torque, psi_sq + 0.05);
  EXPECT_GT(std::hypot(above.u.a, above.u.b), 1.0);
  // At ten times the rated speed no flux keeps the voltage at 1 p.u.
  EXPECT_EQ(rated_flux_sq(m, 10.0, r.torque), 0.0);
}

}  // namespace
}  // namespace imr
