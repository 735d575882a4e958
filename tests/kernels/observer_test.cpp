// The paper's regenerating case (speed 0.05 p.u., load -0.75 p.u.): the
// growth or decay of a small estimation error, simulated with the kernel,
// against the rate a finite-difference linearization of the kernel's own
// one-sample observer map predicts at that operating point.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>

#include "kernels/instance.h"
#include "tests/kernels/paper_keys.h"

namespace imr {
namespace {

using Vec5 = Eigen::Matrix<double, 5, 1>;

Vec2<double> rotate(const Vec2<double>& v, double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {c * v.a - s * v.b, s * v.a + c * v.b};
}
double angle(const Vec2<double>& v) { return std::atan2(v.b, v.a); }

// Observer state (i^, psi^, w^) in the frame of the plant's flux.
struct RegeneratingCase {
  DriveConfig cfg;
  Block<double> settled;  // sensored drive on its periodic steady state
  long k0 = 0;

  explicit RegeneratingCase(double k_c) {
    InstanceSpec s = paper_instance();
    s.p.sensored = 1;  // the controller sees the true state: the observer is an estimator
    testing::key(s, "k_c") = k_c;
    start_at_operating_point(s, 0.05, -0.75, 0, 0);
    prepare(s, cfg.Ts);
    settled = make_block<double>({s});
    k0 = long(1.0 * 314.159 / cfg.Ts);
    run_block_of<FullOrderAfo>(settled, cfg, 0, k0);
  }
  void set(Block<double>& b, const Vec5& z) const {
    const double phi = angle(b.x.plant.psi);
    b.x.obs.i = rotate({z[0], z[1]}, phi);
    b.x.obs.psi = rotate({z[2], z[3]}, phi);
    b.x.obs.omega = z[4];
  }
  Vec5 get(const Block<double>& b) const {
    const double phi = angle(b.x.plant.psi);
    const Vec2<double> i = rotate(b.x.obs.i, -phi), p = rotate(b.x.obs.psi, -phi);
    return Vec5(i.a, i.b, p.a, p.b, b.x.obs.omega);
  }
  Vec5 map(const Vec5& z) const {
    Block<double> b = settled;
    set(b, z);
    run_block_of<FullOrderAfo>(b, cfg, k0, 1);
    return get(b);
  }
  Eigen::Matrix<double, 5, 5> jacobian(const Vec5& z) const {
    Eigen::Matrix<double, 5, 5> jac;
    for (int c = 0; c < 5; ++c) {
      Vec5 zp = z, zm = z;
      zp[c] += 1e-6, zm[c] -= 1e-6;
      jac.col(c) = (map(zp) - map(zm)) / 2e-6;
    }
    return jac;
  }
  Vec5 fixed_point() const {
    Vec5 z = get(settled);
    z[4] = settled.x.plant.omega;
    for (int it = 0; it < 20; ++it) {
      const Vec5 r = map(z) - z;
      z -= (jacobian(z) - Eigen::Matrix<double, 5, 5>::Identity()).fullPivLu().solve(r);
      if (r.norm() < 1e-14) break;
    }
    return z;
  }
};

struct Rates {
  double predicted, simulated;
};

Rates growth_rates(double k_c) {
  const RegeneratingCase rc(k_c);
  const Vec5 z = rc.fixed_point();
  EXPECT_LT((rc.map(z) - z).norm(), 1e-12);
  const Eigen::VectorXcd lambda = rc.jacobian(z).eigenvalues();
  double rho = 0;
  for (int k = 0; k < 5; ++k) rho = std::max(rho, std::abs(lambda[k]));
  const double predicted = std::log(rho) / rc.cfg.Ts;

  // A small error, simulated: fit the growth of its norm between two windows
  // once the faster modes have died out.
  Block<double> b = rc.settled;
  Vec5 dz;
  dz << 1, -1, 0.5, 0.7, 2;
  rc.set(b, z + 1e-6 * dz);
  const long n = long(1.5 * 314.159 / rc.cfg.Ts);
  double log_a = 0, log_b = 0;
  const long ta = n / 2;
  for (long k = 0; k < n; ++k) {
    run_block_of<FullOrderAfo>(b, rc.cfg, rc.k0 + k, 1);
    const double e = (rc.get(b) - z).norm();
    if (k == ta) log_a = std::log(e);
    if (k == n - 1) log_b = std::log(e);
  }
  const double simulated = (log_b - log_a) / (double(n - 1 - ta) * rc.cfg.Ts);
  std::printf("k_c = %g: eigenvalue growth %.6f, simulated %.6f (1/p.u. time)\n", k_c, predicted, simulated);
  return {predicted, simulated};
}

TEST(RegeneratingCase, ClassicalAfoGrowsAtTheLinearizedRate) {
  const Rates r = growth_rates(0.0);
  EXPECT_GT(r.predicted, 0.0);  // the paper: classical AFO unstable here
  EXPECT_NEAR(r.simulated, r.predicted, 0.05 * std::fabs(r.predicted) + 2e-4);
}

TEST(RegeneratingCase, RobustAfoDecaysAtTheLinearizedRate) {
  const Rates r = growth_rates(6.0);
  EXPECT_LT(r.predicted, 0.0);  // the paper: robust AFO (k_c = 6) stable here
  EXPECT_NEAR(r.simulated, r.predicted, 0.05 * std::fabs(r.predicted) + 2e-4);
}

}  // namespace
}  // namespace imr
