#include "bench/peak.h"

#include <immintrin.h>

namespace imr::bench {

namespace {
// Opaque to the optimizer, so constants are not folded into the chains.
template <class T>
T opaque(T x) {
  asm volatile("" : "+v"(x));
  return x;
}
}  // namespace

double fma_chains_f64(long iters) {
  const __m512d m = opaque(_mm512_set1_pd(0.999999)), c = opaque(_mm512_set1_pd(1e-6));  // fixed point 1
  __m512d a[16];
  for (int k = 0; k < 16; ++k) a[k] = opaque(_mm512_set1_pd(1.0 + k * 1e-3));
  for (long i = 0; i < iters; ++i) {
#pragma GCC unroll 16
    for (int k = 0; k < 16; ++k) a[k] = _mm512_fmadd_pd(a[k], m, c);
  }
  __m512d s = a[0];
  for (int k = 1; k < 16; ++k) s = _mm512_add_pd(s, a[k]);
  return _mm512_reduce_add_pd(s);
}

double fma_chains_f32(long iters) {
  const __m512 m = opaque(_mm512_set1_ps(0.999f)), c = opaque(_mm512_set1_ps(1e-3f));
  __m512 a[16];
  for (int k = 0; k < 16; ++k) a[k] = opaque(_mm512_set1_ps(1.0f + k * 1e-3f));
  for (long i = 0; i < iters; ++i) {
#pragma GCC unroll 16
    for (int k = 0; k < 16; ++k) a[k] = _mm512_fmadd_ps(a[k], m, c);
  }
  __m512 s = a[0];
  for (int k = 1; k < 16; ++k) s = _mm512_add_ps(s, a[k]);
  return _mm512_reduce_add_ps(s);
}

double muladd_chains_f64(long iters) {
  // Multiplies alternate by m and 1/m, adds by c and -c: bounded, no denormals.
  const __m512d m = opaque(_mm512_set1_pd(1.0000001)), mi = opaque(_mm512_set1_pd(1.0 / 1.0000001));
  const __m512d c = opaque(_mm512_set1_pd(1e-7)), nc = opaque(_mm512_set1_pd(-1e-7));
  __m512d a[12], b[12];
  for (int k = 0; k < 12; ++k) a[k] = opaque(_mm512_set1_pd(1.0 + k * 1e-3)), b[k] = opaque(_mm512_set1_pd(2.0 + k));
  for (long i = 0; i < iters; i += 2) {
#pragma GCC unroll 12
    for (int k = 0; k < 12; ++k) a[k] = _mm512_mul_pd(a[k], m), b[k] = _mm512_add_pd(b[k], c);
#pragma GCC unroll 12
    for (int k = 0; k < 12; ++k) a[k] = _mm512_mul_pd(a[k], mi), b[k] = _mm512_add_pd(b[k], nc);
  }
  __m512d s = a[0];
  for (int k = 1; k < 12; ++k) s = _mm512_add_pd(s, _mm512_add_pd(a[k], b[k]));
  return _mm512_reduce_add_pd(s) + _mm512_reduce_add_pd(b[0]);
}

}  // namespace imr::bench
