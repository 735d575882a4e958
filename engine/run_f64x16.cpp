// One lane type per translation unit: each is a full instantiation of the
// kernel's time loop, slow to compile, so they build in parallel.
#include "engine/run_blocks.h"

namespace imr::engine {
template void execute_plan<Simd<double, 16>>(const WorkPlan&);
}  // namespace imr::engine
