// The outcome classes of kernels/metrics.h from hand-made window sums: what
// "biased" and "lost" mean for the flux as well as the speed.
#include <gtest/gtest.h>

#include <cmath>

#include "kernels/metrics.h"

namespace imr {
namespace {

// A settled window of n samples per half: constant speed error `dw`, the
// flux estimate `ratio` times the plant's in magnitude and `angle` rad off,
// the error norm squared `err_sq` in both halves (no growth).
MetricAccum<double> settled(double dw, double ratio, double angle, double err_sq) {
  MetricAccum<double> m;
  reset(m);
  const double n = 100;
  m.n1 = m.n2 = n;
  m.err_sq1 = m.err_sq2 = n * err_sq;
  m.speed_err_sum = 2 * n * dw;
  m.speed_err_min = m.speed_err_max = dw;
  m.flux_dot_sum = 2 * n * ratio * std::cos(angle);    // psi_hat . psi with |psi| = 1
  m.flux_cross_sum = -2 * n * ratio * std::sin(angle); // psi_hat x psi
  m.psi_sq_sum = 2 * n;
  m.psi_hat_sq_sum = 2 * n * ratio * ratio;
  return m;
}

Outcome classify(const MetricAccum<double>& m) { return finish_lane(m, 0, 1.0, 10.0, OutcomeThresholds{}).outcome; }

TEST(Outcome, FluxMagnitudeAndAngleAreReported) {
  const LaneMetrics r = finish_lane(settled(0.001, 1.2, 0.1, 0.04), 0, 1.0, 10.0, OutcomeThresholds{});
  EXPECT_NEAR(r.flux_mag_err, 0.2, 1e-12);
  EXPECT_NEAR(r.flux_angle_err, 0.1, 1e-12);
}

TEST(Outcome, ExactEstimateConverges) { EXPECT_EQ(classify(settled(0.001, 1.0, 0.0, 1e-6)), Outcome::converged); }

// The speed right but the flux off: biased, in magnitude or in angle.
TEST(Outcome, WrongFluxWithTheRightSpeedIsBiased) {
  EXPECT_EQ(classify(settled(0.001, 1.08, 0.0, 0.0064)), Outcome::biased);
  EXPECT_EQ(classify(settled(0.001, 0.92, 0.0, 0.0064)), Outcome::biased);
  EXPECT_EQ(classify(settled(0.001, 1.0, 0.08, 0.0064)), Outcome::biased);
  EXPECT_EQ(classify(settled(0.001, 1.03, 0.03, 0.002)), Outcome::converged);
}

// Settled with a large error norm (a 40 % flux error: 0.16 in the norm
// squared, RMS 0.4 > lost) but the speed held: the drive runs, biased. The
// old rule called this lost.
TEST(Outcome, SettledLargeFluxErrorWithTheSpeedHeldIsBiasedNotLost) {
  const MetricAccum<double> m = settled(0.005, 1.4, 0.0, 0.16);
  ASSERT_GT(finish_lane(m, 0, 1.0, 10.0, OutcomeThresholds{}).final_error, OutcomeThresholds{}.lost);
  EXPECT_EQ(classify(m), Outcome::biased);
}

// Lost: the flux collapsed, ran away (beyond 1 -+ flux_lost) or turned away
// (beyond flux_lost rad), or the error norm large with the speed far off too.
TEST(Outcome, CollapsedFluxOrFarSpeedIsLost) {
  EXPECT_EQ(classify(settled(0.001, 0.3, 0.0, 0.49)), Outcome::diverged);
  EXPECT_EQ(classify(settled(0.001, 1.6, 0.0, 0.36)), Outcome::diverged);
  EXPECT_EQ(classify(settled(0.015, 0.75, -0.78, 0.9)), Outcome::diverged);  // 45 degrees off: zero_speed.toml's
  EXPECT_EQ(classify(settled(0.001, 1.0, 0.3, 0.09)), Outcome::biased);
  EXPECT_EQ(classify(settled(0.4, 1.0, 0.0, 0.16)), Outcome::diverged);
  // A limit cycle swinging the speed estimate by +-0.4 about the right mean.
  MetricAccum<double> cycle = settled(0.001, 1.0, 0.0, 0.1);
  cycle.speed_err_min = -0.4, cycle.speed_err_max = 0.4;
  EXPECT_EQ(classify(cycle), Outcome::diverged);
  // The same swing at +-0.1 (error norm small): oscillating, not lost.
  MetricAccum<double> jitter = settled(0.001, 1.0, 0.0, 0.004);
  jitter.speed_err_min = -0.1, jitter.speed_err_max = 0.1;
  EXPECT_EQ(classify(jitter), Outcome::oscillating);
  EXPECT_TRUE(is_lost(Outcome::diverged) && is_lost(Outcome::limit));
  EXPECT_FALSE(is_lost(Outcome::oscillating) || is_lost(Outcome::biased));
}

}  // namespace
}  // namespace imr
