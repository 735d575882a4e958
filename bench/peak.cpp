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

#if defined(__AVX512F__)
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

// Without AVX-512 (this build is -march=native): the same flops per trip on
// 256-bit vectors, two per 512-bit chain (AVX2 + FMA), or plain doubles.
#elif defined(__AVX2__) && defined(__FMA__)
double fma_chains_f64(long iters) {
  const __m256d m = opaque(_mm256_set1_pd(0.999999)), c = opaque(_mm256_set1_pd(1e-6));
  __m256d a[32];
  for (int k = 0; k < 32; ++k) a[k] = opaque(_mm256_set1_pd(1.0 + k * 1e-3));
  for (long i = 0; i < iters; ++i) {
#pragma GCC unroll 32
    for (int k = 0; k < 32; ++k) a[k] = _mm256_fmadd_pd(a[k], m, c);
  }
  double out[4], sum = 0;
  for (int k = 0; k < 32; ++k) {
    _mm256_storeu_pd(out, a[k]);
    sum += out[0] + out[1] + out[2] + out[3];
  }
  return sum;
}

double fma_chains_f32(long iters) {
  const __m256 m = opaque(_mm256_set1_ps(0.999f)), c = opaque(_mm256_set1_ps(1e-3f));
  __m256 a[32];
  for (int k = 0; k < 32; ++k) a[k] = opaque(_mm256_set1_ps(1.0f + k * 1e-3f));
  for (long i = 0; i < iters; ++i) {
#pragma GCC unroll 32
    for (int k = 0; k < 32; ++k) a[k] = _mm256_fmadd_ps(a[k], m, c);
  }
  float out[8];
  double sum = 0;
  for (int k = 0; k < 32; ++k) {
    _mm256_storeu_ps(out, a[k]);
    for (float x : out) sum += x;
  }
  return sum;
}

double muladd_chains_f64(long iters) {
  const __m256d m = opaque(_mm256_set1_pd(1.0000001)), mi = opaque(_mm256_set1_pd(1.0 / 1.0000001));
  const __m256d c = opaque(_mm256_set1_pd(1e-7)), nc = opaque(_mm256_set1_pd(-1e-7));
  __m256d a[24], b[24];
  for (int k = 0; k < 24; ++k) a[k] = opaque(_mm256_set1_pd(1.0 + k * 1e-3)), b[k] = opaque(_mm256_set1_pd(2.0 + k));
  for (long i = 0; i < iters; i += 2) {
#pragma GCC unroll 24
    for (int k = 0; k < 24; ++k) a[k] = _mm256_mul_pd(a[k], m), b[k] = _mm256_add_pd(b[k], c);
#pragma GCC unroll 24
    for (int k = 0; k < 24; ++k) a[k] = _mm256_mul_pd(a[k], mi), b[k] = _mm256_add_pd(b[k], nc);
  }
  double out[4], sum = 0;
  for (int k = 0; k < 24; ++k) {
    _mm256_storeu_pd(out, _mm256_add_pd(a[k], b[k]));
    sum += out[0] + out[1] + out[2] + out[3];
  }
  return sum;
}
#else
double fma_chains_f64(long iters) {
  double a[128];
  for (int k = 0; k < 128; ++k) a[k] = opaque(1.0 + k * 1e-3);
  const double m = opaque(0.999999), c = opaque(1e-6);
  for (long i = 0; i < iters; ++i)
    for (double& x : a) x = __builtin_fma(x, m, c);
  double s = 0;
  for (double x : a) s += x;
  return s;
}
double fma_chains_f32(long iters) {
  float a[256];
  for (int k = 0; k < 256; ++k) a[k] = opaque(1.0f + k * 1e-3f);
  const float m = opaque(0.999f), c = opaque(1e-3f);
  for (long i = 0; i < iters; ++i)
    for (float& x : a) x = __builtin_fmaf(x, m, c);
  double s = 0;
  for (float x : a) s += x;
  return s;
}
double muladd_chains_f64(long iters) {
  double a[96], b[96];
  for (int k = 0; k < 96; ++k) a[k] = opaque(1.0 + k * 1e-3), b[k] = opaque(2.0 + k);
  const double m = opaque(1.0000001), mi = opaque(1.0 / 1.0000001), c = opaque(1e-7);
  for (long i = 0; i < iters; i += 2) {
    for (int k = 0; k < 96; ++k) a[k] *= m, b[k] += c;
    for (int k = 0; k < 96; ++k) a[k] *= mi, b[k] -= c;
  }
  double s = 0;
  for (int k = 0; k < 96; ++k) s += a[k] + b[k];
  return s;
}
#endif

#if defined(__AVX512F__)
const char* peak_isa() { return "zmm (AVX-512)"; }
double peak_flops_per_cycle() { return 32; }
#elif defined(__AVX2__) && defined(__FMA__)
const char* peak_isa() { return "ymm (AVX2 + FMA)"; }
double peak_flops_per_cycle() { return 16; }
#else
const char* peak_isa() { return "scalar doubles"; }
double peak_flops_per_cycle() { return 4; }
#endif

}  // namespace imr::bench
