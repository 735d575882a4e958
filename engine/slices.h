// One instance block over the horizon in slices, for the traces
// (simulate.cpp; the block runner, run_blocks.h, slices a job's blocks
// together, to compact their lanes between slices): a stop request is seen
// between slices, and a plant step (InstanceSpec::plant_step_at, the same
// sample for every lane of a study) ends a slice so the plant's
// coefficients change between two calls of the step.
#pragma once

#include <algorithm>
#include <type_traits>

#include "kernels/instance.h"

namespace imr::engine {

// Slices are multiples of 32 samples (where the kernel checks for an
// all-diverged block), so without a plant step the result is that of one
// call over the horizon. `step_plant()` is called at `step_at`; `go(first)`
// before the slice starting at `first`, false to stop. Returns the sample after the last one
// run, or -1 if `go` stopped it. `cfg` and `opt` (the block's options) may be
// folded (kernels/folded.h).
template <class O, class Block, class C, class OC, class Sink, class StepPlant, class Go>
long run_in_slices(Block& blk, const C& cfg, const OC& opt, long steps, long step_at, Sink& sink,
                   StepPlant&& step_plant, Go&& go) {
  constexpr long kSlice = 4096;
  long end = 0;
  for (long first = 0; first < steps;) {
    if (!go(first)) return -1;
    if (first == step_at) step_plant();
    long n = std::min(kSlice, steps - first);
    if (first < step_at && step_at < first + n) n = step_at - first;
    end = run_block_t<std::remove_cvref_t<decltype(blk.p.sensored)>, O, Sink, C, OC>(blk, cfg, opt, first, n, sink);
    if (end < first + n || none_of(blk.active)) break;
    first += n;
  }
  return end;
}

}  // namespace imr::engine
