// The AVX2 body of grey_halved. This file alone is compiled with -mavx2 and
// includes no C++ library or OpenCV header: an inline function built here
// for AVX2 could otherwise be the copy the linker keeps for the whole
// program, and fault on a machine without it. Called only after a runtime
// check (grey_halve.cpp).
#include "pipeline/motion/grey_halve_kernels.h"

#include <immintrin.h>

namespace motiontrack::grey_halve_detail {

namespace {

// Each 128-bit lane holds 16 pixels (48 bytes) spread over three registers;
// mask [ch][chunk] gathers channel ch's bytes held in register `chunk`
// (index -128: leave zero), so three shuffles and two ORs give a channel.
struct DeinterleaveMasks {
  __m256i m[3][3];
};

DeinterleaveMasks make_masks() {
  DeinterleaveMasks masks;
  for (int ch = 0; ch < 3; ++ch)
    for (int chunk = 0; chunk < 3; ++chunk) {
      alignas(32) signed char bytes[32];
      for (int i = 0; i < 16; ++i) {
        const int src = 3 * i + ch;
        bytes[i] = bytes[i + 16] = src / 16 == chunk ? (signed char)(src % 16) : (signed char)-128;
      }
      masks.m[ch][chunk] = _mm256_load_si256(reinterpret_cast<const __m256i*>(bytes));
    }
  return masks;
}

inline __m256i load_two_lanes(const unsigned char* p, int lo, int hi) {
  const __m128i l = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + lo));
  const __m128i h = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + hi));
  return _mm256_inserti128_si256(_mm256_castsi128_si256(l), h, 1);
}

inline __m256i channel(const __m256i c[3], const __m256i m[3]) {
  return _mm256_or_si256(
      _mm256_or_si256(_mm256_shuffle_epi8(c[0], m[0]), _mm256_shuffle_epi8(c[1], m[1])),
      _mm256_shuffle_epi8(c[2], m[2]));
}

// The rounded grey of four pixels per lane from their (b, g) and (r, 1)
// 16-bit pairs: one multiply-add each gives b*B + g*G and r*R + half.
inline __m256i grey4(__m256i bg16, __m256i r116) {
  const __m256i bg_weights = _mm256_set1_epi32((kG << 16) | kB);
  const __m256i r1_weights = _mm256_set1_epi32(((1 << (kShift - 1)) << 16) | kR);
  return _mm256_srli_epi32(
      _mm256_add_epi32(_mm256_madd_epi16(bg16, bg_weights), _mm256_madd_epi16(r116, r1_weights)),
      kShift);
}

// The grey of 32 pixels (96 bytes at p): lane 0 pixels 0-15, lane 1 16-31.
inline __m256i grey32(const unsigned char* p, const DeinterleaveMasks& k) {
  const __m256i c[3] = {load_two_lanes(p, 0, 48), load_two_lanes(p, 16, 64),
                        load_two_lanes(p, 32, 80)};
  const __m256i b = channel(c, k.m[0]), g = channel(c, k.m[1]), r = channel(c, k.m[2]);
  const __m256i zero = _mm256_setzero_si256(), one = _mm256_set1_epi8(1);
  const __m256i bg_lo = _mm256_unpacklo_epi8(b, g), bg_hi = _mm256_unpackhi_epi8(b, g);
  const __m256i r1_lo = _mm256_unpacklo_epi8(r, one), r1_hi = _mm256_unpackhi_epi8(r, one);
  // Pixels 0-3, 4-7, 8-11 and 12-15 of each lane; the packs keep that order.
  const __m256i y0 = grey4(_mm256_unpacklo_epi8(bg_lo, zero), _mm256_unpacklo_epi8(r1_lo, zero));
  const __m256i y1 = grey4(_mm256_unpackhi_epi8(bg_lo, zero), _mm256_unpackhi_epi8(r1_lo, zero));
  const __m256i y2 = grey4(_mm256_unpacklo_epi8(bg_hi, zero), _mm256_unpacklo_epi8(r1_hi, zero));
  const __m256i y3 = grey4(_mm256_unpackhi_epi8(bg_hi, zero), _mm256_unpackhi_epi8(r1_hi, zero));
  return _mm256_packus_epi16(_mm256_packs_epi32(y0, y1), _mm256_packs_epi32(y2, y3));
}

inline void prefetch_96_bytes(const unsigned char* p) {
  _mm_prefetch(reinterpret_cast<const char*>(p), _MM_HINT_T0);
  _mm_prefetch(reinterpret_cast<const char*>(p + 64), _MM_HINT_T0);
}

} // namespace

int halve_rows_avx2(const unsigned char* a, const unsigned char* b, unsigned char* out,
                    int out_cols) {
  static const DeinterleaveMasks masks = make_masks();
  const __m256i ones = _mm256_set1_epi8(1), two = _mm256_set1_epi16(2);
  const int simd_cols = out_cols & ~15; // 16 outputs from 32 inputs a step
  // A frame just taken from memory: the prefetcher alone leaves one core
  // waiting on it (0.28 ms at 720p, against 0.15 ms when the frame is in
  // cache); asking for the pair of rows after next as these are read brings
  // that to 0.19 ms. A prefetch past the frame's end never faults.
  const long ahead = 4 * (b - a);
  for (int x = 0; x < simd_cols; x += 16) {
    prefetch_96_bytes(a + 6 * x + ahead);
    prefetch_96_bytes(b + 6 * x + ahead);
    // Horizontal pairs by a multiply-add with ones, then the two rows' sum.
    const __m256i pa = _mm256_maddubs_epi16(grey32(a + 6 * x, masks), ones);
    const __m256i pb = _mm256_maddubs_epi16(grey32(b + 6 * x, masks), ones);
    const __m256i mean = _mm256_srli_epi16(_mm256_add_epi16(_mm256_add_epi16(pa, pb), two), 2);
    // Lane 0 holds outputs 0-7 and lane 1 outputs 8-15: pack, join the lanes.
    const __m256i packed = _mm256_permute4x64_epi64(_mm256_packus_epi16(mean, mean), 0x08);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + x), _mm256_castsi256_si128(packed));
  }
  return simd_cols;
}

} // namespace motiontrack::grey_halve_detail
