// The AVX2 body of FastCorners: fast_score for 32 pixels at once. This file
// alone is built with -mavx2 and includes no library header (see
// grey_halve_avx2.cpp for why).
#include "pipeline/motion/fast_corners_kernels.h"

#include <immintrin.h>

namespace motiontrack::fast_corners_detail {

namespace {

// The least value along each of the 16 arcs of 9 (k, k+1, ..., k+8, round
// the circle), by doubling: arcs of 2, 4, 8, then one more; the largest.
inline __m256i best_arc_minimum(const __m256i d[16]) {
  __m256i m2[16], m4[16], m8[16];
  for (int k = 0; k < 16; ++k)
    m2[k] = _mm256_min_epu8(d[k], d[(k + 1) & 15]);
  for (int k = 0; k < 16; ++k)
    m4[k] = _mm256_min_epu8(m2[k], m2[(k + 2) & 15]);
  for (int k = 0; k < 16; ++k)
    m8[k] = _mm256_min_epu8(m4[k], m4[(k + 4) & 15]);
  __m256i best = _mm256_min_epu8(m8[0], d[8]);
  for (int k = 1; k < 16; ++k)
    best = _mm256_max_epu8(best, _mm256_min_epu8(m8[k], d[(k + 8) & 15]));
  return best;
}

} // namespace

namespace {

// fast_score of the 32 pixels from c, into out.
inline void score32(const unsigned char* c, const long offset[16], __m256i t, unsigned char* out) {
  const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(c));
  __m256i darker[16], brighter[16];
  for (int k = 0; k < 16; ++k) {
    const __m256i q = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(c + offset[k]));
    darker[k] = _mm256_subs_epu8(v, q); // the circle darker: v - q, else 0
    brighter[k] = _mm256_subs_epu8(q, v);
  }
  const __m256i best = _mm256_max_epu8(best_arc_minimum(darker), best_arc_minimum(brighter));
  // best > threshold: a corner, scoring best - 1; otherwise 0.
  const __m256i no_corner = _mm256_cmpeq_epi8(_mm256_subs_epu8(best, t), _mm256_setzero_si256());
  const __m256i score = _mm256_andnot_si256(no_corner, _mm256_sub_epi8(best, _mm256_set1_epi8(1)));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out), score);
}

} // namespace

int fast_scores_avx2(const unsigned char* p, long stride, int threshold, int n,
                     unsigned char* out) {
  if (n < 32)
    return 0;
  long offset[16];
  for (int k = 0; k < 16; ++k)
    offset[k] = kCircle[k][0] + kCircle[k][1] * stride;
  const __m256i t = _mm256_set1_epi8((char)threshold);
  // Steps of 32; the last one ends at n, overlapping the one before (the
  // same scores again) rather than leaving a tail to the scalar score.
  for (int x = 0; x < n; x += 32) {
    if (x + 32 > n)
      x = n - 32;
    score32(p + x, offset, t, out + x);
  }
  return n;
}

} // namespace motiontrack::fast_corners_detail
