// move_lane (kernels/lane_transfer.h): an instance moved to another block
// and lane between two samples goes on exactly as in its own lane, bit for
// bit, diverging lanes and the noise stream included (the engine's lane
// compaction rests on it).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/instance.h"
#include "kernels/lane_transfer.h"
#include "kernels/observers.h"

namespace imr {
namespace {

// Classical AFO instances at operating points that converge, bias and
// diverge, with parameter errors and sensor noise; 2 x W of them.
std::vector<InstanceSpec> population(int count) {
  std::vector<InstanceSpec> out;
  for (int n = 0; n < count; ++n) {
    const double omegas[] = {0.03, 0.05, -0.05, 0.0, 0.1, 0.3, -0.3, 0.02};
    InstanceSpec s = paper_instance();
    s.model_machine.Rs *= 1.0 + 0.2 * double(n % 3 - 1);
    s.model_machine.Rr *= 1.0 - 0.15 * double(n % 2) + 0.01 * double(n / 8);
    s.p.sensors.noise = 0.002;
    s.noise_key = stream_key(1, std::uint64_t(n));
    start_at_operating_point(s, omegas[n % 8], (n / 8) % 2 ? 0.5 : -0.75, 0.02, 0.02);
    prepare(s, DriveConfig{}.Ts);
    out.push_back(s);
  }
  return out;
}

// Lane `a` of block x and lane `b` of block y hold the same bits.
template <class B>
bool same_lane(const B& x, int a, const B& y, int b) {
  bool same = true;
  const auto cmp = [&](const auto& u, const auto& v) {
    const auto p = lane_get(u, a), q = lane_get(v, b);
    if constexpr (sizeof(p) == 8)
      same = same && std::bit_cast<std::uint64_t>(p) == std::bit_cast<std::uint64_t>(q);
    else
      same = same && std::bit_cast<std::uint32_t>(p) == std::bit_cast<std::uint32_t>(q);
  };
  for_each_leaf(cmp, x.p, y.p);
  for_each_leaf(cmp, x.x, y.x);
  for_each_leaf(cmp, x.m, y.m);
  return same && lane_get(x.noise_key, a) == lane_get(y.noise_key, b) && bool(x.active[a]) == bool(y.active[b]);
}

template <class L>
void expect_moved_lanes_go_on(const char* what) {
  constexpr int W = width_v<L>;
  using O = FullOrderAfo;
  DriveConfig cfg;
  cfg.noise = true;
  const long steps = 12000, early = 2500, late = 7000;
  set_window(cfg, steps, 0.5);
  const std::vector<InstanceSpec> specs = population(2 * W);
  const std::vector<InstanceSpec> first(specs.begin(), specs.begin() + W), second(specs.begin() + W, specs.end());
  BlockFor<L, O> a_ref = make_block<L, O>(first), b_ref = make_block<L, O>(second);
  NoTrace sink;
  run_block_t<L, O, NoTrace>(a_ref, cfg, 0, steps, sink);
  run_block_t<L, O, NoTrace>(b_ref, cfg, 0, steps, sink);

  // The population: lane 4 of the first block freezes before `late`
  // (inside the metrics window), lane 0 runs to the horizon.
  const double late_time = double(late) * cfg.Ts;
  ASSERT_LT(double(lane_get(a_ref.m.diverged_at, 4)), late_time) << what;
  ASSERT_GT(double(lane_get(a_ref.m.diverged_at, 4)), double(early) * cfg.Ts) << what;
  ASSERT_FALSE(std::isfinite(double(lane_get(a_ref.m.diverged_at, 0)))) << what;
  ASSERT_GT(late, cfg.window_start);

  // The same blocks, with lane 2 of a and lane W-3 of b swapped after
  // `early` samples (before any lane froze), then lanes 0 (live, halfway
  // through its window) and 4 (frozen) of a copied over lanes 0 and 1 of b
  // after `late` samples, b carrying them on.
  BlockFor<L, O> a = make_block<L, O>(first), b = make_block<L, O>(second), keep{};
  run_block_t<L, O, NoTrace>(a, cfg, 0, early, sink);
  run_block_t<L, O, NoTrace>(b, cfg, 0, early, sink);
  move_lane(keep, 0, a, 2);
  move_lane(a, 2, b, W - 3);
  move_lane(b, W - 3, keep, 0);
  run_block_t<L, O, NoTrace>(a, cfg, early, late - early, sink);
  run_block_t<L, O, NoTrace>(b, cfg, early, late - early, sink);
  move_lane(b, 0, a, 0);
  move_lane(b, 1, a, 4);
  run_block_t<L, O, NoTrace>(a, cfg, late, steps - late, sink);
  run_block_t<L, O, NoTrace>(b, cfg, late, steps - late, sink);

  EXPECT_TRUE(same_lane(a, 2, b_ref, W - 3)) << what;
  EXPECT_TRUE(same_lane(b, W - 3, a_ref, 2)) << what;
  EXPECT_TRUE(same_lane(b, 0, a_ref, 0)) << what << ": the live lane moved in its window";
  EXPECT_TRUE(same_lane(b, 1, a_ref, 4)) << what << ": the frozen lane";
  for (int l = 0; l < W; ++l) {
    if (l != 2) {
      EXPECT_TRUE(same_lane(a, l, a_ref, l)) << what << " lane " << l << " of the first block";
    }
    if (l > 1 && l != W - 3) {
      EXPECT_TRUE(same_lane(b, l, b_ref, l)) << what << " lane " << l << " of the second";
    }
  }
}

TEST(LaneTransfer, AMovedInstanceGoesOnAsInItsOwnLane) {
  expect_moved_lanes_go_on<Simd<double, 8>>("f64x8");
  expect_moved_lanes_go_on<Simd<float, 16>>("f32x16");
}

}  // namespace
}  // namespace imr
