// Instantiations of the time loop under plain C names, for the no-calls
// check: the default block (double x16) with the paper's observers and the
// literature's, and float x32.
#include "kernels/instance.h"
#include "kernels/observers.h"

namespace {
template <class L, imr::ObserverKind K>
[[gnu::flatten]] long probe(imr::Block<L>& b, const imr::DriveConfig& cfg, long n) {
  imr::NoTrace sink;
  return imr::run_block_t<L, imr::FullOrder<K>, imr::NoTrace>(b, cfg, 0, n, sink);
}
template <class L, class O>
[[gnu::flatten]] long probe_of(imr::BlockFor<L, O>& b, const imr::DriveConfig& cfg, long n) {
  imr::NoTrace sink;
  return imr::run_block_t<L, O, imr::NoTrace>(b, cfg, 0, n, sink);
}
using D16 = imr::Simd<double, 16>;
using F32 = imr::Simd<float, 32>;
}  // namespace

#define IMR_PROBE(name, L, K) \
  extern "C" [[gnu::flatten]] long name(imr::Block<L>& b, const imr::DriveConfig& c, long n) { return probe<L, K>(b, c, n); }

IMR_PROBE(imr_probe_d16_afo, D16, imr::ObserverKind::afo)
IMR_PROBE(imr_probe_d16_nafo, D16, imr::ObserverKind::nafo)
IMR_PROBE(imr_probe_f32_afo, F32, imr::ObserverKind::afo)

#define IMR_PROBE_OF(name, L, O)                                                                       \
  extern "C" [[gnu::flatten]] long name(imr::BlockFor<L, O>& b, const imr::DriveConfig& c, long n) { \
    return probe_of<L, O>(b, c, n);                                                                  \
  }

IMR_PROBE_OF(imr_probe_d16_reduced_order_rs, D16, imr::ReducedOrderRsObserver)
IMR_PROBE_OF(imr_probe_d16_mras, D16, imr::MrasObserver)
IMR_PROBE_OF(imr_probe_f32_reduced_order_rs, F32, imr::ReducedOrderRsObserver)
