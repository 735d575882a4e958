// Lane primitives: the same answer on every lane type.
#include <gtest/gtest.h>

#include <cmath>

#include "kernels/dual.h"
#include "kernels/rng.h"

namespace imr {
namespace {

using D16 = Simd<double, 16>;
using F32 = Simd<float, 32>;

TEST(Lane, SelectMinMaxSqrtMatchScalarPerLane) {
  D16 x([](int k) { return double(k) - 7.5; });
  const D16 y = select(x > 0.0, lane_sqrt(x), lane_min(x, D16(-3.0)));
  for (int k = 0; k < 16; ++k) {
    const double xs = double(k) - 7.5;
    EXPECT_EQ(y[k], select(xs > 0.0, lane_sqrt(xs), lane_min(xs, -3.0)));
  }
}

TEST(Lane, RoundNearestIsTiesToEven) {
  EXPECT_EQ(round_nearest(2.5), 2.0);
  EXPECT_EQ(round_nearest(3.5), 4.0);
  EXPECT_EQ(round_nearest(-1.2), -1.0);
  EXPECT_EQ(round_nearest(2.5f), 2.0f);
  const F32 v([](int k) { return float(k) * 0.25f - 4.0f; });
  const F32 r = round_nearest(v);
  for (int k = 0; k < 32; ++k) EXPECT_EQ(r[k], std::nearbyint(float(k) * 0.25f - 4.0f));
}

TEST(Noise, UnitVarianceZeroMeanAndBounded) {
  const std::uint64_t key = stream_key(7, 1, 2);
  double sum = 0, sq = 0, mx = 0;
  const int n = 200000;
  for (int s = 0; s < n; ++s) {
    const double z = unit_noise<double>(key, std::uint64_t(s), 0);
    sum += z;
    sq += z * z;
    mx = std::max(mx, std::fabs(z));
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sq / n, 1.0, 0.01);
  EXPECT_LE(mx, 2.0 * 1.7320508075688772 + 1e-12);
}

TEST(Noise, SimdLanesEqualScalarStreams) {
  Simd<std::uint64_t, 16> keys([](int k) { return stream_key(3, std::uint64_t(k), 9); });
  for (std::uint64_t step : {0ull, 1ull, 12345ull}) {
    const D16 zd = unit_noise<D16>(keys, step, 1);
    const F32 zf = unit_noise<F32>(Simd<std::uint64_t, 32>([&](int k) { return std::uint64_t(keys[k % 16]); }), step, 1);
    for (int k = 0; k < 16; ++k) {
      EXPECT_EQ(zd[k], unit_noise<double>(stream_key(3, std::uint64_t(k), 9), step, 1));
      EXPECT_EQ(zf[k], unit_noise<float>(stream_key(3, std::uint64_t(k), 9), step, 1));
    }
  }
}

TEST(Dual, DerivativesOfProductQuotientSqrt) {
  using Dl = Dual<2>;
  const Dl x = Dl::variable(2.0, 0), y = Dl::variable(3.0, 1);
  const Dl f = lane_sqrt(x * y) / (x + y);  // sqrt(xy)/(x+y)
  const double r = std::sqrt(6.0);
  EXPECT_DOUBLE_EQ(f.v, r / 5);
  EXPECT_NEAR(f.d[0], (3.0 / (2 * r)) / 5 - r / 25, 1e-15);
  EXPECT_NEAR(f.d[1], (2.0 / (2 * r)) / 5 - r / 25, 1e-15);
  EXPECT_EQ(select(x < y, x, y).v, 2.0);
}

}  // namespace
}  // namespace imr
