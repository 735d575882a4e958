// Member-wise access to the per-lane aggregates (kernels/members.h): every
// leaf once, in the order of memory, on every lane type; the select, sum and
// lane transfer built on it.
#include <gtest/gtest.h>

#include <cstddef>

#include "kernels/instance.h"
#include "kernels/observers.h"

namespace imr {
namespace {

using D8 = Simd<double, 8>;

// Leaf k of a struct of doubles is the double at offset k (IMR_ELEM's index).
template <class S>
void expect_leaves_in_memory_order(const char* what) {
  S s{};
  const auto p = leaf_pointers<double>(s);
  ASSERT_EQ(p.size() * sizeof(double), sizeof(S)) << what;
  for (std::size_t k = 0; k < p.size(); ++k)
    EXPECT_EQ(reinterpret_cast<const char*>(p[k]) - reinterpret_cast<const char*>(&s), std::ptrdiff_t(k * sizeof(double)))
        << what << " leaf " << k;
}

TEST(Members, LeavesAreEveryMemberInMemoryOrder) {
  expect_leaves_in_memory_order<DriveParams<double, ObserverGains>>("DriveParams");
  expect_leaves_in_memory_order<MetricAccum<double>>("MetricAccum");
  for_each_observer([&]<class O>() {
    expect_leaves_in_memory_order<DriveState<double, O::template State>>(O::name);
    expect_leaves_in_memory_order<typename O::template Params<double>>(O::name);
  });
  EXPECT_EQ(IMR_ELEM(DriveState<double>, obs.k_f), 18);
  DriveState<double> x{};
  *leaf_pointers<double>(x)[std::size_t(IMR_ELEM(DriveState<double>, obs.psi.b))] = 2.5;
  EXPECT_EQ(x.obs.psi.b, 2.5);
}

TEST(Members, SelectAndSumGoLeafByLeaf) {
  DriveState<D8> a{}, b{};
  int k = 0;
  for_each_leaf([&](D8& x, D8& y) { x = D8(double(++k)), y = D8([&](int l) { return -double(k) - l; }); }, a, b);
  EXPECT_EQ(k, 19);
  const mask_t<D8> m = D8([](int l) { return double(l % 2); }) == D8(0.0);
  const DriveState<D8> s = select_all(m, a, b);
  for (int l = 0; l < 8; ++l) {
    const DriveState<double> sl = get_lane(s, l);
    EXPECT_EQ(sl.plant.i.a, l % 2 == 0 ? 1.0 : -1.0 - l) << l;
    EXPECT_EQ(sl.obs.k_f, l % 2 == 0 ? 19.0 : -19.0 - l) << l;
  }
  EXPECT_EQ(sum_all(a.obs)[3], 12.0 + 13 + 14 + 15 + 16 + 17 + 18 + 19);
}

TEST(Members, SetAndGetLaneRoundTripEveryLeaf) {
  MetricAccum<D8> m{};
  for (int l = 0; l < 8; ++l) {
    MetricAccum<double> v{};
    double n = 0;
    for_each_leaf([&](double& x) { x = 100 * l + ++n; }, v);
    set_lane(m, l, v);
  }
  for (int l = 0; l < 8; ++l) {
    double n = 0;
    const MetricAccum<double> v = get_lane(m, l);
    for_each_leaf([&](const double& x) { EXPECT_EQ(x, 100 * l + ++n); }, v);
  }
}

}  // namespace
}  // namespace imr
