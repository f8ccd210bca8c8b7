// The AVX2 body of OrbFeatures::describe: ORB's 512 pattern points rotated
// and rounded 8 at a time. This file alone is built with -mavx2 and
// includes no library header (see grey_halve_avx2.cpp for why). The same
// float operations as the portable loop (a multiply each, then the sum; no
// fused multiply-add), and _mm256_cvtps_epi32 rounds half to even as
// cvRound does: the same bits.
#include "pipeline/motion/orb_descriptor_kernels.h"

#include <immintrin.h>

namespace motiontrack::orb_descriptor_detail {

void describe_avx2(const unsigned char* centre, int step, float a, float b, const float* px,
                   const float* py, unsigned char* desc) {
  alignas(32) int offset[kPoints];
  const __m256i vstep = _mm256_set1_epi32(step);
  const __m256 va = _mm256_set1_ps(a), vb = _mm256_set1_ps(b);
  for (int i = 0; i < kPoints; i += 8) {
    const __m256 x0 = _mm256_loadu_ps(px + i), y0 = _mm256_loadu_ps(py + i);
    const __m256 x = _mm256_sub_ps(_mm256_mul_ps(x0, va), _mm256_mul_ps(y0, vb));
    const __m256 y = _mm256_add_ps(_mm256_mul_ps(x0, vb), _mm256_mul_ps(y0, va));
    const __m256i at =
        _mm256_add_epi32(_mm256_mullo_epi32(_mm256_cvtps_epi32(y), vstep), _mm256_cvtps_epi32(x));
    _mm256_store_si256(reinterpret_cast<__m256i*>(offset + i), at);
  }
  for (int i = 0; i < kPoints / 16; ++i) {
    int bits = 0;
    for (int q = 0; q < 8; ++q)
      bits |= int(centre[offset[16 * i + 2 * q]] < centre[offset[16 * i + 2 * q + 1]]) << q;
    desc[i] = (unsigned char)bits;
  }
}

} // namespace motiontrack::orb_descriptor_detail
