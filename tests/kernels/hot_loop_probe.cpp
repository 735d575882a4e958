// An instantiation of the default block's time loop (double x16, AFO,
// dynamometer, with noise) under a plain C name, for the no-calls check.
#include "kernels/instance.h"

extern "C" [[gnu::flatten]] long imr_hot_loop_probe(imr::Block<imr::Simd<double, 16>>& b, const imr::DriveConfig& cfg, long n) {
  imr::NoTrace sink;
  return imr::run_block_t<imr::Simd<double, 16>, imr::ObserverKind::afo, imr::ControlMode::dynamometer, true>(
      b, cfg, 0, n, sink);
}
