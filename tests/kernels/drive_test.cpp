// The closed loop: sensored start-up, and every observer variant sensorless
// with exact parameters in motoring, against the analytic equilibrium.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <ostream>

#include "kernels/instance.h"
#include "kernels/trace.h"
#include "tests/kernels/equilibrium.h"
#include "tests/kernels/paper_keys.h"

namespace imr {
namespace {

constexpr double kSecond = 314.1592653589793;  // p.u. time of one second

TEST(SensoredDrive, StartUpToRatedSpeedWithSmallOvershootAndFluxHeld) {
  DriveConfig cfg;
  cfg.mode = ControlMode::speed;
  InstanceSpec s = paper_instance();
  s.p.sensored = 1;
  start_at_standstill(s);
  s.speed = {{0, 0}, {0.05 * kSecond, 0}, {0.05 * kSecond, 1.0}};
  prepare(s, cfg.Ts);
  Block<double> b = make_block<double>({s});
  const long steps = long(2.0 * kSecond / cfg.Ts);
  double peak = 0, flux_dev = 0;
  for (long k = 0; k < steps; k += 10) {
    run_block_of<FullOrderAfo>(b, cfg, k, 10);
    peak = std::max(peak, b.x.plant.omega);
    flux_dev = std::max(flux_dev, std::fabs(norm2(b.x.plant.psi) - 1.0));
  }
  EXPECT_GT(peak, 1.0);
  EXPECT_LT(peak, 1.05);
  EXPECT_NEAR(b.x.plant.omega, 1.0, 2e-3);
  EXPECT_LT(flux_dev, 0.05);
  EXPECT_NEAR(norm2(b.x.plant.psi), 1.0, 1e-3);
}

struct Variant {
  const char* name;
  ObserverKind kind;
  KfMode kf;
  double k_c, gamma1;
  int nafo_sign = -1;
};

void PrintTo(const Variant& v, std::ostream* os) { *os << v.name; }

class SensorlessMotoring : public ::testing::TestWithParam<Variant> {};

// Steady-state speed error of the sampled kernel against the continuous
// equilibrium of the same equations: equal to within O(Ts) effects.
TEST_P(SensorlessMotoring, SpeedErrorMatchesItsEquilibrium) {
  const Variant v = GetParam();
  DriveConfig cfg;
  InstanceSpec s = paper_instance();
  testing::set_kind(s, v.kind);
  testing::set_kf(s, v.kf);
  testing::key(s, "nafo_sign") = v.nafo_sign;
  testing::key(s, "k_c") = v.k_c;
  testing::key(s, "gamma1") = v.gamma1;
  if (v.kind == ObserverKind::nafo) testing::key(s, "gamma") = 1.0;  // (48): gamma = 1 p.u.
  const double w = 0.5, T = 0.5;
  start_at_operating_point(s, w, T, 0.02, 0.02);
  prepare(s, cfg.Ts);
  const long steps = long(3.0 * kSecond / cfg.Ts);
  set_window(cfg, steps, 0.2);
  Block<double> b = make_block<double>({s});
  testing::run_paper(s, b, cfg, 0, steps);
  const LaneMetrics m = lane_metrics(b, 0, cfg, steps, OutcomeThresholds{});
  const testing::Equilibrium eq = testing::sensorless_equilibrium(s, w, T);
  ASSERT_TRUE(eq.converged);
  ASSERT_TRUE(b.active) << v.name;
  const double bias = eq.omega_hat - w;
  // The kernel holds the NAFO's speed per sample: its bias differs from the
  // continuous one by a few percent of itself.
  EXPECT_NEAR(m.speed_err_mean, bias, 4e-4 + 0.08 * std::fabs(bias)) << v.name << ": equilibrium bias " << bias;
  std::printf("%-22s speed error %+.6f  equilibrium %+.6f\n", v.name, m.speed_err_mean, bias);
  EXPECT_LT(m.speed_err_pp, 1e-4) << v.name;  // settled, not oscillating
  EXPECT_NEAR(m.te_mean, eq.torque, 2e-3) << v.name;
  RecordProperty("speed_error", std::to_string(m.speed_err_mean));
  RecordProperty("equilibrium_bias", std::to_string(bias));
}

INSTANTIATE_TEST_SUITE_P(
    Variants, SensorlessMotoring,
    ::testing::Values(Variant{"classical_afo", ObserverKind::afo, KfMode::constant, 0, 0},
                      Variant{"leakage_afo", ObserverKind::afo, KfMode::constant, 0, 0.05},
                      Variant{"robust_afo_const", ObserverKind::afo, KfMode::constant, 6, 0},
                      Variant{"robust_afo_omega_hat", ObserverKind::afo, KfMode::omega_hat, 6, 0},
                      Variant{"robust_afo_sign_ref", ObserverKind::afo, KfMode::sign_ref, 6, 0},
                      Variant{"robust_afo_sign_hat", ObserverKind::afo, KfMode::sign_hat, 6, 0},
                      Variant{"robust_afo_eq49", ObserverKind::afo, KfMode::eq49, 6, 0},
                      Variant{"nafo_const", ObserverKind::nafo, KfMode::constant, 6, 0},
                      Variant{"nafo_sign_ref", ObserverKind::nafo, KfMode::sign_ref, 6, 0},
                      Variant{"nafo_eq49", ObserverKind::nafo, KfMode::eq49, 6, 0}),
    [](const auto& info) { return std::string(info.param.name); });

// The NAFO (gamma = 1, k_c = 6, exact parameters) at (0.5, 0.5) for 2 s
// with the sign keys given.
Outcome nafo_motoring_outcome(int nafo_sign, KfMode kf = KfMode::constant, int kf_rule_sign = 1) {
  DriveConfig cfg;
  InstanceSpec s = paper_instance();
  testing::set_kind(s, ObserverKind::nafo);
  testing::key(s, "gamma") = 1.0;
  testing::key(s, "k_c") = 6;
  testing::key(s, "nafo_sign") = nafo_sign;
  testing::set_kf(s, kf);
  testing::key(s, "kf_rule_sign") = kf_rule_sign;
  start_at_operating_point(s, 0.5, 0.5, 0.02, 0.02);
  prepare(s, cfg.Ts);
  Block<double> b = make_block<double>({s});
  const long steps = long(2.0 * kSecond / cfg.Ts);
  set_window(cfg, steps, 0.2);
  run_block_of<FullOrderNafo>(b, cfg, 0, steps);
  return lane_metrics(b, 0, cfg, steps, OutcomeThresholds{}).outcome;
}

// The printed sign of (44)/(48) is positive feedback: with exact parameters
// the literal NAFO leaves the true speed in motoring.
TEST(SensorlessMotoring, LiteralNafoSignDiverges) {
  EXPECT_EQ(nafo_motoring_outcome(+1), Outcome::diverged);
}

// The printed rule (49) (k_f = +1 when i^ x u < 0) turns the robust term
// against the speed in motoring: the working reading is k_f = sgn(i^ x u).
TEST(SensorlessMotoring, LiteralEq49SignLosesTheNafo) {
  EXPECT_TRUE(is_unstable(nafo_motoring_outcome(-1, KfMode::eq49, -1)));
  // the working reading holds the same point
  EXPECT_EQ(nafo_motoring_outcome(-1, KfMode::eq49, +1), Outcome::converged);
}

}  // namespace
}  // namespace imr

namespace imr {
namespace {

TEST(Trace, RecordsTheChosenLaneDecimated) {
  DriveConfig cfg;
  std::vector<InstanceSpec> specs;
  for (double w : {0.2, 0.6}) {
    InstanceSpec s = paper_instance();
    start_at_operating_point(s, w, 0.3, 0.02, 0.02);
    prepare(s, cfg.Ts);
    specs.push_back(s);
  }
  Block<Simd<double, 8>> b = make_block<Simd<double, 8>>(specs);
  TraceRecorder rec(1, 10, 1000);
  run_block_of<FullOrderAfo>(b, cfg, 0, 1000, rec);
  ASSERT_EQ(rec.rows.size(), 100u);
  EXPECT_DOUBLE_EQ(rec.rows[3].t, 30 * cfg.Ts);
  EXPECT_DOUBLE_EQ(rec.rows[0].omega, 0.6);  // lane 1, not lane 0
  EXPECT_NEAR(rec.rows[0].omega_hat, 0.62, 1e-12);
  EXPECT_NEAR(rec.rows.back().omega_hat, 0.6, 0.01);
}

}  // namespace
}  // namespace imr
