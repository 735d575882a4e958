// The plant alone: coefficients, analytic steady state, integrator order.
#include <gtest/gtest.h>

#include <cmath>

#include "kernels/instance.h"

namespace imr {
namespace {

TEST(Coefficients, MatchTableOnePerUnit) {
  const Coeffs<double> c = coefficients(table1_pu());
  EXPECT_NEAR(c.a3, 5.4302, 1e-4);  // MODEL.md: 5.43 with Table I (the paper prints 5.08)
  EXPECT_NEAR(c.a4, 5.6809, 1e-4);
  EXPECT_NEAR(c.a5, -0.032 / 2.04, 1e-15);
  EXPECT_NEAR(c.a6, 0.032 * 1.95 / 2.04, 1e-15);
  EXPECT_LT(c.a1, 0);
}

// The continuous steady-state voltage, rotating at omega_s, evaluated at
// every RK stage time.
struct RotatingVoltage {
  SteadyState<double> ss;
  Vec2<double> at(double t) const {
    const double c = std::cos(ss.omega_s * t), s = std::sin(ss.omega_s * t);
    return cmul(Vec2<double>{c, s}, ss.u);
  }
};

PlantState<double> integrate(const MachineParams<double>& mp, const RotatingVoltage& v, PlantState<double> x,
                             double h, long n, double mech) {
  const Coeffs<double> c = coefficients(mp);
  double t = 0;
  for (long k = 0; k < n; ++k) {
    x = rk4_step<double>(x, h, [&](double dt, const PlantState<double>& y) {
      return plant_rhs(c, y, v.at(t + dt), v.ss.torque, mech);
    });
    t += h;
  }
  return x;
}

TEST(SteadyState, PlantKeepsInvariantsOverOneSecond) {
  const MachineParams<double> mp = table1_pu();
  const Coeffs<double> c = coefficients(mp);
  for (const auto& [w, T] : {std::pair{0.5, 0.5}, {0.05, -0.75}, {-0.8, 0.3}, {1.0, 0.74}}) {
    const RotatingVoltage v{steady_state(mp, w, T, 1.0)};
    const PlantState<double> x0{v.ss.i, v.ss.psi, w};
    const double h = 0.0471238898038469 / 8;  // 4 sub-steps: 1.7e-9 at 1 p.u.
    const PlantState<double> x = integrate(mp, v, x0, h, long(std::round(314.159 / h)), 1.0);
    EXPECT_NEAR(norm2(x.psi), 1.0, 1e-9) << w << " " << T;
    EXPECT_NEAR(cross(x.psi, x.i), cross(x0.psi, x0.i), 1e-9);
    EXPECT_NEAR(dot(x.psi, x.i), dot(x0.psi, x0.i), 1e-9);
    EXPECT_NEAR(x.omega, w, 1e-9);
    EXPECT_NEAR(torque(c, x.psi, x.i), T, 1e-9);
  }
}

TEST(SteadyState, ZeroSynchronousFrequencyLine) {
  // omega_s = omega + Rr*T/|psi|^2 in p.u.
  const MachineParams<double> mp = table1_pu();
  const SteadyState<double> ss = steady_state(mp, 0.032 * 0.75, -0.75, 1.0);
  EXPECT_NEAR(ss.omega_s, 0.0, 1e-15);
}

// A transient from standstill with a step of voltage: RK4 error falls ~16x
// when the step is halved; the exact-hold plant equals fine RK4.
TEST(Integrators, Rk4IsFourthOrderAndExactHoldAgrees) {
  const MachineParams<double> mp = table1_pu();
  const Coeffs<double> c = coefficients(mp);
  const Vec2<double> u{0.3, 0.2};
  const double omega = 0.7, T = 2.0;
  auto run_rk4 = [&](long n) {
    PlantState<double> x{{0.1, 0}, {0.5, 0}, omega};
    const double h = T / double(n);
    for (long k = 0; k < n; ++k)
      x = rk4_step<double>(x, h, [&](double, const PlantState<double>& y) { return plant_rhs(c, y, u, 0.0, 0.0); });
    return x;
  };
  const PlantState<double> ref = run_rk4(1 << 14);
  auto err = [&](const PlantState<double>& x) { return std::sqrt(norm2(x.i - ref.i) + norm2(x.psi - ref.psi)); };
  const double e1 = err(run_rk4(32)), e2 = err(run_rk4(64));
  EXPECT_NEAR(e1 / e2, 16.0, 1.5);

  PlantState<double> x{{0.1, 0}, {0.5, 0}, omega};
  const Complex2x2<double> m = plant_matrix(c, omega);
  const double h = T / 40;
  for (int k = 0; k < 40; ++k) linear_hold_step(m, c.a4 * u, Vec2<double>{0, 0}, x.i, x.psi, h, 14);
  EXPECT_LT(err(x), 1e-12);
}

TEST(Profiles, PiecewiseLinearStepsAndRamps) {
  Profile<double> p{};
  set_profile_lane(p, 0, {{1, 0}, {1, -0.75}, {3, -0.75}, {4, 0.25}});
  EXPECT_EQ(profile_value(p, 0.5), 0.0);
  EXPECT_EQ(profile_value(p, 1.0), -0.75);
  EXPECT_DOUBLE_EQ(profile_value(p, 3.5), -0.25);
  EXPECT_DOUBLE_EQ(profile_value(p, 9.0), 0.25);
}

}  // namespace
}  // namespace imr
