#include "engine/sequential.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace imr::engine {

namespace {

// Lentz's continued fraction for I_x(a, b), converging for x < (a+1)/(a+b+2).
double beta_fraction(double a, double b, double x) {
  constexpr double tiny = 1e-300, eps = 1e-16;
  double c = 1, d = 1 - (a + b) * x / (a + 1);
  if (std::fabs(d) < tiny) d = tiny;
  d = 1 / d;
  double f = d;
  for (int m = 1; m <= 10000; ++m) {
    const double m2 = 2.0 * m;
    double num = m * (b - m) * x / ((a + m2 - 1) * (a + m2));
    for (int half = 0; half < 2; ++half) {
      d = 1 + num * d;
      if (std::fabs(d) < tiny) d = tiny;
      c = 1 + num / c;
      if (std::fabs(c) < tiny) c = tiny;
      d = 1 / d;
      const double delta = c * d;
      f *= delta;
      if (half == 1 && std::fabs(delta - 1) < eps) return f;
      num = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1));
    }
  }
  return f;
}

// The p in [0, 1] at which the increasing function g crosses `target`, by
// bisection to the last bit (deterministic: no tolerance to tune).
template <class G>
double crossing(G&& g, double target) {
  double lo = 0, hi = 1;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (g(mid) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double incomplete_beta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) +
                                b * std::log1p(-x));
  if (x < (a + 1) / (a + b + 2)) return front * beta_fraction(a, b, x) / a;
  return 1 - front * beta_fraction(b, a, 1 - x) / b;
}

void clopper_pearson95(int k, int n, double& lo, double& hi) {
  if (n <= 0) {
    lo = 0, hi = 1;
    return;
  }
  constexpr double tail = 0.025;
  // P(X >= k; n, p) = I_p(k, n - k + 1), increasing in p.
  lo = k <= 0 ? 0.0 : crossing([&](double p) { return incomplete_beta(k, n - k + 1, p); }, tail);
  // P(X <= k; n, p) = 1 - I_p(k + 1, n - k), decreasing in p: its
  // complement crosses 1 - tail where it crosses tail.
  hi = k >= n ? 1.0 : crossing([&](double p) { return incomplete_beta(k + 1, n - k, p); }, 1 - tail);
}

bool decided(int k, int n, const std::vector<double>& levels) {
  double lo = 0, hi = 1;
  clopper_pearson95(k, n, lo, hi);
  for (double level : levels)
    if (lo <= level && level <= hi) return false;
  return true;
}

int fewest_deciding(const std::vector<double>& levels) {
  if (levels.empty()) return 1;
  const double lo = *std::min_element(levels.begin(), levels.end()), hi = *std::max_element(levels.begin(), levels.end());
  // 0 of n: the upper bound is 1 - 0.025^(1/n); n of n: the lower 0.025^(1/n).
  const double n = std::max(std::log(0.025) / std::log1p(-lo), std::log(0.025) / std::log(hi));
  int k = std::max(1, int(std::floor(n)) - 1);
  while (!(decided(0, k, levels) && decided(k, k, levels))) ++k;
  return k;
}

int samples_used(const std::vector<bool>& unstable, int round, const std::vector<double>& levels) {
  const int size = int(unstable.size());
  int k = 0;
  for (int n = 0; n < size;) {
    const int next = std::min(size, n + round);
    for (; n < next; ++n) k += unstable[std::size_t(n)] ? 1 : 0;
    if (n < size && decided(k, n, levels)) return n;
  }
  return size;
}

}  // namespace imr::engine
