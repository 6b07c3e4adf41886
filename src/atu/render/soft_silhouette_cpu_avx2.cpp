// The soft silhouette's band loops with 8 lanes (soft_silhouette_spans.h). This file alone is
// compiled with -mavx2 (not -mfma: the products and sums round as the SSE2 path's do), and it
// includes no library header but the standard one, so no inline function of a shared header is
// compiled here for AVX2 and then linked into code that runs on a CPU without it.
#include <immintrin.h>

#include "atu/render/soft_silhouette_spans.h"

namespace atu::render::kernels {
namespace {

struct Avx2Lanes {
  using V = __m256;
  using I = __m256i;
  static constexpr int kWidth = 8;
  static V set1(float a) { return _mm256_set1_ps(a); }
  static V zero() { return _mm256_setzero_ps(); }
  static V iota() { return _mm256_set_ps(7.0f, 6.0f, 5.0f, 4.0f, 3.0f, 2.0f, 1.0f, 0.0f); }
  static V all_ones() { return _mm256_castsi256_ps(_mm256_set1_epi32(-1)); }
  static V load(const float* p) { return _mm256_loadu_ps(p); }
  static void store(float* p, V a) { _mm256_storeu_ps(p, a); }
  static V add(V a, V b) { return _mm256_add_ps(a, b); }
  static V sub(V a, V b) { return _mm256_sub_ps(a, b); }
  static V mul(V a, V b) { return _mm256_mul_ps(a, b); }
  static V div(V a, V b) { return _mm256_div_ps(a, b); }
  static V min(V a, V b) { return _mm256_min_ps(a, b); }
  static V max(V a, V b) { return _mm256_max_ps(a, b); }
  static V bit_and(V a, V b) { return _mm256_and_ps(a, b); }
  static V bit_or(V a, V b) { return _mm256_or_ps(a, b); }
  static V and_not(V mask, V b) { return _mm256_andnot_ps(mask, b); }
  // The SSE2 comparisons' semantics: ordered and quiet, false for NaN (neq: true for NaN).
  static V lt(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_LT_OS); }
  static V le(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_LE_OS); }
  static V ge(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_GE_OS); }
  static V gt(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_GT_OS); }
  static V eq(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_EQ_OQ); }
  static V neq(V a, V b) { return _mm256_cmp_ps(a, b, _CMP_NEQ_UQ); }
  static bool any(V mask) { return _mm256_movemask_ps(mask) != 0; }
  static I truncate(V a) { return _mm256_cvttps_epi32(a); }
  static V to_float(I a) { return _mm256_cvtepi32_ps(a); }
  static I add_int(I a, int b) { return _mm256_add_epi32(a, _mm256_set1_epi32(b)); }
  static V exponent_bits(I a) { return _mm256_castsi256_ps(_mm256_slli_epi32(a, 23)); }
  static float sum(V a) {
    alignas(32) float v[8];
    _mm256_storeu_ps(v, a);
    return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
  }
};

}  // namespace

void forward_band_avx2(const BandOfRows<float>& band, float* keep_image) { forward_band_lanes<Avx2Lanes>(band, keep_image); }

void backward_band_avx2(const BandOfRows<float>& band, const float* grad_image_alpha, const float* keep_image, float* grad_vertices) {
  backward_band_lanes<Avx2Lanes>(band, grad_image_alpha, keep_image, grad_vertices);
}

}  // namespace atu::render::kernels
