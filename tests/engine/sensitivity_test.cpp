// Sobol indices (engine/sensitivity.h): the estimators against analytic
// indices of known functions, the pick-freeze design against run's own
// draws, an input the drive cannot see, and (tests/engine/sobol_openturns.py,
// its own CTest entry) OpenTURNS on run's outputs.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "cli_support.h"
#include "test_studies.h"
#include "engine/samples.h"
#include "engine/sensitivity.h"
#include "engine/study.h"
#include "kernels/rng.h"

namespace imr::engine {
namespace {

// The outputs of g over a pick-freeze design of independent U(-pi, pi)
// inputs drawn here (not the engine's draws).
template <class G>
std::vector<double> design_outputs(std::size_t n, std::size_t d, G g) {
  std::vector<std::vector<double>> a(n, std::vector<double>(d)), b = a;
  for (std::size_t r = 0; r < n; ++r)
    for (std::size_t i = 0; i < d; ++i) {
      a[r][i] = M_PI * (2 * uniform01(stream_key(11, r), i) - 1);
      b[r][i] = M_PI * (2 * uniform01(stream_key(12, r), i) - 1);
    }
  std::vector<double> f;
  for (std::size_t r = 0; r < n; ++r) f.push_back(g(a[r]));
  for (std::size_t r = 0; r < n; ++r) f.push_back(g(b[r]));
  for (std::size_t i = 0; i < d; ++i)
    for (std::size_t r = 0; r < n; ++r) {
      std::vector<double> x = a[r];
      x[i] = b[r][i];
      f.push_back(g(x));
    }
  return f;
}

// Ishigami's function (a = 7, b = 0.1), whose indices are known in closed
// form: S = (0.3139, 0.4424, 0), ST = (0.5576, 0.4424, 0.2437).
TEST(SobolIndices, IshigamisAnalyticIndicesLieInTheirIntervals) {
  const std::size_t n = 8192;
  const auto f = design_outputs(n, 3, [](const std::vector<double>& x) {
    return std::sin(x[0]) + 7 * std::sin(x[1]) * std::sin(x[1]) + 0.1 * std::pow(x[2], 4) * std::sin(x[0]);
  });
  const SobolOutput o = sobol_indices(f, n, 3, 300, 7);
  ASSERT_TRUE(o.defined);
  const double s[3] = {0.3139, 0.4424, 0.0}, st[3] = {0.5576, 0.4424, 0.2437};
  // Twelve 95 % intervals: each analytic value within its interval widened
  // by half its width on either side (so a 5 % miss is not a failure, a
  // wrong estimator is), and the intervals narrow.
  const auto covers = [](double lo, double hi, double v) { return lo - (hi - lo) / 2 <= v && v <= hi + (hi - lo) / 2; };
  for (std::size_t i = 0; i < 3; ++i) {
    const SobolIndex& x = o.index[i];
    EXPECT_TRUE(covers(x.first_lo, x.first_hi, s[i])) << i << ": [" << x.first_lo << ", " << x.first_hi << "]";
    EXPECT_TRUE(covers(x.total_lo, x.total_hi, st[i])) << i << ": [" << x.total_lo << ", " << x.total_hi << "]";
    EXPECT_LT(x.first_hi - x.first_lo, 0.1) << i;
    EXPECT_LT(x.total_hi - x.total_lo, 0.1) << i;
    EXPECT_TRUE(x.significant) << i;
  }
  // The variance: 1/2 + a^2/8 + b pi^4/5 + b^2 pi^8/18.
  EXPECT_NEAR(o.variance, 0.5 + 49.0 / 8 + 0.1 * std::pow(M_PI, 4) / 5 + 0.01 * std::pow(M_PI, 8) / 18, 0.4);
}

// An additive function: S = ST = (1/5, 4/5), and an input it ignores has
// both exactly 0 (fA = fA_B(i) row by row), not significant.
TEST(SobolIndices, AnAdditiveFunctionAndAnIgnoredInput) {
  const std::size_t n = 4096;
  const auto f = design_outputs(n, 3, [](const std::vector<double>& x) { return x[0] + 2 * x[1]; });
  const SobolOutput o = sobol_indices(f, n, 3, 200, 3);
  ASSERT_TRUE(o.defined);
  EXPECT_NEAR(o.index[0].first, 0.2, 0.03);
  EXPECT_NEAR(o.index[1].first, 0.8, 0.03);
  EXPECT_NEAR(o.index[0].total, 0.2, 0.02);
  EXPECT_NEAR(o.index[1].total, 0.8, 0.03);
  EXPECT_EQ(o.index[2].total, 0.0);
  EXPECT_EQ(o.index[2].total_hi, 0.0);
  EXPECT_FALSE(o.index[2].significant);
  // A constant output has no variance, and no indices; a missing point none either.
  EXPECT_FALSE(sobol_indices(std::vector<double>(5 * 16, 1.0), 16, 3, 10, 1).defined);
  std::vector<double> g = f;
  g[5] = std::nan("");
  const SobolOutput m = sobol_indices(g, n, 3, 10, 1);
  EXPECT_FALSE(m.defined);
  EXPECT_EQ(m.missing, 1);
}

const std::string kStudy = std::string(R"(
[grid]
speed = [0.0]
torque = [-0.55]
[mc]
samples = 4
seed = 9
[uncertainty]
Rs = { uniform = 0.1 }
Rr = { uniform = 0.1 }
J = { uniform = 0.5 }
[tolerance]
sobol_samples = 64
bootstrap = 100
)") + imr::test::kRobustAfo;

// A and B are the samples run draws (0..N-1 and N..2N-1 of a study with
// 2N samples); A_B(i) takes quantity i, and nothing else, from B.
TEST(SobolDesign, IsRunsOwnSamplesPickedAndFrozen) {
  const Study st = load_study("t.toml", {}, kStudy);
  const SobolDesign d = sobol_design(st);
  ASSERT_EQ(d.a.size(), 64u);
  ASSERT_EQ(d.inputs.size(), 3u);
  const Study twice = load_study("t.toml", {"mc.samples=128"}, kStudy);
  const std::vector<SampleDraw> run_draws = draw_samples(twice);
  for (std::size_t r = 0; r < 64; ++r)
    for (int q = 0; q < kQuantityCount; ++q) {
      EXPECT_EQ(design_point(d, r).q[q], run_draws[r].q[q]);
      EXPECT_EQ(design_point(d, 64 + r).q[q], run_draws[64 + r].q[q]);
      for (std::size_t i = 0; i < 3; ++i)
        EXPECT_EQ(design_point(d, (2 + i) * 64 + r).q[q], run_draws[q == int(d.inputs[i]) ? 64 + r : r].q[q]);
    }
  EXPECT_EQ(design_sample(d, 64 + 5), 69u);
  EXPECT_EQ(design_sample(d, 3 * 64 + 5), 5u);
}

// At zero speed, regenerating, the robust AFO fails on the samples whose
// model Rs is above the plant's: Rs carries the failures (its total index
// near 1, significant); the inertia, which a held speed never sees, has
// total indices of exactly 0 for the failures and the growth rate.
TEST(CellSensitivity, RsDrivesTheFailuresAndTheInertiaNothing) {
  const Study st = load_study("t.toml", {}, kStudy);
  const SobolDesign d = sobol_design(st);
  const std::optional<CellSensitivity> s = cell_sensitivity(st, make_cells(st)[0], 0, 0, d, nullptr);
  ASSERT_TRUE(s.has_value());
  ASSERT_TRUE(s->feasible);
  ASSERT_TRUE(s->failure_indices.defined);
  EXPECT_EQ(d.inputs[0], Quantity::Rs);
  EXPECT_EQ(d.inputs[2], Quantity::J);
  EXPECT_GT(s->failure_indices.index[0].total_lo, 0.5);
  EXPECT_TRUE(s->failure_indices.index[0].significant);
  EXPECT_EQ(s->failure_indices.index[2].total, 0.0);
  EXPECT_FALSE(s->failure_indices.index[2].significant);
  // No growth indices where some drives have no equilibrium (a model Rs
  // above the plant's loses it here) ...
  EXPECT_FALSE(s->growth_indices.defined);
  EXPECT_GT(s->growth_indices.missing, 0);
  // ... and at 0.05 p.u., where all have one, Rs sets the growth rate and J
  // again nothing.
  const Study moving = load_study("t.toml", {"grid.speed=[0.05]"}, kStudy);
  const std::optional<CellSensitivity> g = cell_sensitivity(moving, make_cells(moving)[0], 0, 0, d, nullptr);
  ASSERT_TRUE(g.has_value());
  ASSERT_TRUE(g->growth_indices.defined);
  EXPECT_GT(g->growth_indices.index[0].total_lo, 0.5);
  EXPECT_EQ(g->growth_indices.index[2].total, 0.0);
  // The failures are run's: A's are the instances of samples 0..63.
  int unstable = 0;
  for (std::size_t r = 0; r < 64; ++r) unstable += s->failure[r] > 0;
  EXPECT_GT(unstable, 10);
  EXPECT_LT(unstable, 54);
}

}  // namespace
}  // namespace imr::engine
