#include "engine/paired.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <tuple>

#include "engine/sequential.h"
#include "kernels/rng.h"

namespace imr::engine {

double mcnemar_exact_p(int b, int c) {
  const int n = b + c, k = std::min(b, c);
  if (n == 0) return 1;
  // P(X <= k) = I_{1/2}(n - k, k + 1), the binomial's tail as a beta function.
  return std::min(1.0, 2 * incomplete_beta(double(n - k), double(k + 1), 0.5));
}

std::vector<double> benjamini_hochberg(const std::vector<double>& p) {
  const std::size_t m = p.size();
  std::vector<std::size_t> order(m);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p[a] < p[b]; });
  std::vector<double> q(m);
  double running = 1;
  for (std::size_t r = m; r-- > 0;) {
    running = std::min(running, p[order[r]] * double(m) / double(r + 1));
    q[order[r]] = std::min(1.0, running);
  }
  return q;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The machine drawn at position k of bootstrap resample r of n machines.
std::size_t resampled(std::uint64_t key, int r, std::size_t k, std::size_t n) {
  return std::min(n - 1, std::size_t(uniform01(key, std::uint64_t(r) * n + k) * double(n)));
}

// The 2.5 % and 97.5 % points of sorted resampled values (nearest rank).
std::pair<double, double> percentile95(std::vector<double>& v) {
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    const std::size_t rank = std::size_t(std::ceil(q * double(v.size())));
    return v[std::min(v.size() - 1, rank > 0 ? rank - 1 : 0)];
  };
  return {at(0.025), at(0.975)};
}

}  // namespace

PairedDifference clustered_difference(const std::vector<double>& d, std::size_t cells, int bootstrap,
                                      std::uint64_t key) {
  PairedDifference out;
  const std::size_t n = d.size();
  if (n == 0 || cells == 0) return out;
  const double scale = 1.0 / (double(cells) * double(n));
  out.difference = std::accumulate(d.begin(), d.end(), 0.0) * scale;
  out.lo = out.hi = out.difference;
  if (bootstrap <= 0) return out;
  std::vector<double> v;
  for (int r = 0; r < bootstrap; ++r) {
    double s = 0;
    for (std::size_t k = 0; k < n; ++k) s += d[resampled(key, r, k, n)];
    v.push_back(s * scale);
  }
  std::tie(out.lo, out.hi) = percentile95(v);
  return out;
}

ClusteredFraction clustered_fraction(const std::vector<double>& unstable, const std::vector<double>& pairs,
                                     int bootstrap, std::uint64_t key) {
  ClusteredFraction out;
  const std::size_t n = std::min(unstable.size(), pairs.size());
  const double total = std::accumulate(pairs.begin(), pairs.begin() + std::ptrdiff_t(n), 0.0);
  if (n == 0 || !(total > 0)) return {kNaN, kNaN, kNaN};
  out.fraction = std::accumulate(unstable.begin(), unstable.begin() + std::ptrdiff_t(n), 0.0) / total;
  out.lo = out.hi = out.fraction;
  if (bootstrap <= 0) return out;
  std::vector<double> v;
  for (int r = 0; r < bootstrap; ++r) {
    double u = 0, p = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t m = resampled(key, r, k, n);
      u += unstable[m], p += pairs[m];
    }
    // A resample of machines that met no pair says nothing: left out.
    if (p > 0) v.push_back(u / p);
  }
  if (!v.empty()) std::tie(out.lo, out.hi) = percentile95(v);
  return out;
}

}  // namespace imr::engine
