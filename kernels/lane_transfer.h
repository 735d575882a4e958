// One instance moved from a lane of one block to a lane of another, whole:
// its parameters, state, metric accumulators, noise stream and activity.
// Every operation of the step is lane-wise, so an instance moved between
// two samples goes on exactly as it would have in its first lane (the
// engine's lane compaction, engine/run_blocks.h).
#pragma once

#include "kernels/drive.h"

namespace imr {

template <class L, template <class> class OS, template <class> class OP, class OO>
void move_lane(Block<L, OS, OP, OO>& dst, int to, const Block<L, OS, OP, OO>& src, int from) {
  const auto copy = [&](auto& d, const auto& s) { lane_set(d, to, lane_get(s, from)); };
  for_each_leaf(copy, dst.p, src.p);
  for_each_leaf(copy, dst.x, src.x);
  for_each_leaf(copy, dst.m, src.m);
  lane_set(dst.noise_key, to, lane_get(src.noise_key, from));
  if constexpr (width_v<L> == 1)
    dst.active = src.active;
  else
    dst.active[to] = bool(src.active[from]);
}

}  // namespace imr
