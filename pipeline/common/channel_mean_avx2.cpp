// The AVX2 body of bgr_mean. This file alone is compiled with -mavx2 and
// includes no C++ library or OpenCV header (see grey_halve_avx2.cpp for
// why). Called only after a runtime check (channel_mean.cpp).
#include "pipeline/common/channel_mean_kernels.h"

#include <immintrin.h>

namespace motiontrack::channel_mean_detail {

size_t add_channel_sums_avx2(const unsigned char* p, size_t bytes, uint64_t sums[3]) {
  // 96 bytes (three registers) hold 32 whole pixels; byte i of register k
  // is channel (32 k + i) mod 3. A mask keeps one channel's bytes, and a
  // sum of absolute differences against zero adds them up, 8 at a time,
  // into 64-bit lanes that cannot overflow.
  __m256i mask[3][3];
  for (int k = 0; k < 3; ++k)
    for (int ch = 0; ch < 3; ++ch) {
      alignas(32) unsigned char m[32];
      for (int i = 0; i < 32; ++i)
        m[i] = (32 * k + i) % 3 == ch ? 0xFF : 0;
      mask[k][ch] = _mm256_load_si256(reinterpret_cast<const __m256i*>(m));
    }
  const __m256i zero = _mm256_setzero_si256();
  __m256i acc[3] = {zero, zero, zero};
  const size_t blocks = bytes / 96;
  for (size_t b = 0; b < blocks; ++b, p += 96)
    for (int k = 0; k < 3; ++k) {
      const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 32 * k));
      for (int ch = 0; ch < 3; ++ch)
        acc[ch] =
            _mm256_add_epi64(acc[ch], _mm256_sad_epu8(_mm256_and_si256(v, mask[k][ch]), zero));
    }
  for (int ch = 0; ch < 3; ++ch) {
    alignas(32) uint64_t lanes[4];
    _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), acc[ch]);
    sums[ch] += lanes[0] + lanes[1] + lanes[2] + lanes[3];
  }
  return blocks * 96;
}

} // namespace motiontrack::channel_mean_detail
