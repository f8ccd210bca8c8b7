#include "pipeline/detect/crop.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h> // part of x86-64 itself
#endif

#include <opencv2/imgproc.hpp>

#include "pipeline/common/buffer_pool.h"

namespace motiontrack {

cv::Mat crop_square(const cv::Mat& image, cv::Point2d centre, double side, int out_size,
                    const cv::Scalar& fill) {
  const double s = out_size / side;
  // Output pixel (u, v) samples frame point centre + ((u, v) − (out−1)/2) / s.
  const double half = (out_size - 1) / 2.0;
  cv::Matx23d A(s, 0, half - s * centre.x, 0, s, half - s * centre.y);
  // A detection worker (the NCC detector's) crops a few times per
  // target-frame, always at the same sizes: its buffers are used again
  // (pipeline/common/buffer_pool.h).
  thread_local BufferPool crops(4);
  cv::Mat out = crops.acquire(cv::Size(out_size, out_size), image.type());
  cv::warpAffine(image, out, A, cv::Size(out_size, out_size), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 fill);
  return out;
}

namespace {

// crop_square_float reproduces warpAffine's bilinear fixed point for an
// 8-bit image (OpenCV 4.6, imgwarp.cpp), so that its values are the 8-bit
// crop's exactly: a sample coordinate is rounded to 1/1024 px, then cut to
// 1/32 px (its tap and the weight of the next, 0..31); the four weights are
// products of those (exact: multiples of 1/1024), the sum rounded once.
// Because the square is axis-aligned, the x coordinate depends on the output
// column alone and y on the row alone, so the products separate exactly in
// integers: a row blend (32 - wy) a + wy b, at most 32 * 255, then a column
// blend of two of those, at most 1024 * 255, + 512 >> 10.
constexpr int kAbScale = 1 << 10; // OpenCV's AB_SCALE
constexpr int kSteps = 32;        // OpenCV's INTER_TAB_SIZE
constexpr int kRoundDelta = kAbScale / kSteps / 2;

struct Tap {
  int index;  // the left or upper source pixel
  int weight; // of the next pixel, in 1/32
};
Tap tap_of(int fixed) {     // a coordinate in 1/1024 px, already rounded
  const int t = fixed >> 5; // to 1/32 px, towards minus infinity as OpenCV's shift
  return {t >> 5, t & (kSteps - 1)};
}

int column_value(int left, int right, int wx) { // row blends in, the 8-bit value out
  return ((kSteps - wx) * left + wx * right + kAbScale / 2) >> 10;
}

// One output row's blend of two source rows (nullptr: outside the image,
// read as the border value) over `count` values.
void blend_rows(const uchar* a, const uchar* b, int wy, const uchar* border, int cn, int count,
                int16_t* out) {
  int i = 0;
#if defined(__SSE2__)
  if (a != nullptr && b != nullptr) {
    const __m128i wa = _mm_set1_epi16(int16_t(kSteps - wy)), wb = _mm_set1_epi16(int16_t(wy));
    const __m128i zero = _mm_setzero_si128();
    for (; i + 16 <= count; i += 16) {
      const __m128i va = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i));
      const __m128i vb = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i));
      const __m128i lo = _mm_add_epi16(_mm_mullo_epi16(_mm_unpacklo_epi8(va, zero), wa),
                                       _mm_mullo_epi16(_mm_unpacklo_epi8(vb, zero), wb));
      const __m128i hi = _mm_add_epi16(_mm_mullo_epi16(_mm_unpackhi_epi8(va, zero), wa),
                                       _mm_mullo_epi16(_mm_unpackhi_epi8(vb, zero), wb));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), lo);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i + 8), hi);
    }
  }
#endif
  for (; i < count; ++i) {
    const int va = a != nullptr ? a[i] : border[i % cn];
    const int vb = b != nullptr ? b[i] : border[i % cn];
    out[i] = int16_t((kSteps - wy) * va + wy * vb);
  }
}

#if defined(__SSE2__)
// Four column blends of a 3-channel pixel (and one value of the next, which
// its own blend overwrites): left and right are 4 row blends each.
void store_column_blend(__m128i left, __m128i right, int wx, float* o) {
  const __m128i w = _mm_set1_epi32(int(uint16_t(kSteps - wx)) | (wx << 16));
  __m128i sum = _mm_madd_epi16(_mm_unpacklo_epi16(left, right), w);
  sum = _mm_srai_epi32(_mm_add_epi32(sum, _mm_set1_epi32(kAbScale / 2)), 10);
  _mm_storeu_ps(o, _mm_cvtepi32_ps(sum));
}

__m128i load4_u8(const uchar* p) { // as 16-bit lanes
  int v;
  std::memcpy(&v, p, 4);
  return _mm_unpacklo_epi8(_mm_cvtsi32_si128(v), _mm_setzero_si128());
}
#endif

// One output row of a 3-channel crop that reduces by more than 2: its four
// taps read directly, no blended source row (which would span more source
// columns than the crop has outputs).
void direct_row(const cv::Mat& image, const uchar* a, const uchar* b, int wy,
                const std::vector<Tap>& xs, const uchar* border, float* o) {
  const int n = int(xs.size());
  const auto px = [&](const uchar* row, int x, int k) {
    return row != nullptr && x >= 0 && x < image.cols ? int(row[3 * x + k]) : int(border[k]);
  };
  for (int u = 0; u < n; ++u) {
    const int x = xs[u].index, wx = xs[u].weight;
#if defined(__SSE2__)
    // Inside, with the 4-byte read of pixel x + 1 ending in pixel x + 2; the
    // last output pixel is written by the scalar path (4-wide stores).
    if (a != nullptr && b != nullptr && x >= 0 && x + 2 < image.cols && u + 1 < n) {
      const __m128i wa = _mm_set1_epi16(int16_t(kSteps - wy)), wb = _mm_set1_epi16(int16_t(wy));
      const __m128i left = _mm_add_epi16(_mm_mullo_epi16(load4_u8(a + 3 * x), wa),
                                         _mm_mullo_epi16(load4_u8(b + 3 * x), wb));
      const __m128i right = _mm_add_epi16(_mm_mullo_epi16(load4_u8(a + 3 * x + 3), wa),
                                          _mm_mullo_epi16(load4_u8(b + 3 * x + 3), wb));
      store_column_blend(left, right, wx, o + 3 * u);
      continue;
    }
#endif
    for (int k = 0; k < 3; ++k) {
      const int left = (kSteps - wy) * px(a, x, k) + wy * px(b, x, k);
      const int right = (kSteps - wy) * px(a, x + 1, k) + wy * px(b, x + 1, k);
      o[3 * u + k] = float(column_value(left, right, wx));
    }
  }
}

} // namespace

void crop_square_float(const cv::Mat& image, cv::Point2d centre, double side, int out_size,
                       const cv::Scalar& fill, cv::Mat& out) {
  CV_Assert(image.depth() == CV_8U && image.channels() <= 4 && out_size > 0 && side > 0);
  const int cn = image.channels();
  out.create(out_size, out_size, CV_MAKETYPE(CV_32F, cn));
  // crop_square's matrix, inverted as warpAffine inverts it.
  const double s = out_size / side, half = (out_size - 1) / 2.0;
  const double tx = half - s * centre.x, ty = half - s * centre.y;
  // warpAffine's inverse of diag(s, s): s / (s * s), not 1 / s, to the bit.
  const double step = s * (1.0 / (s * s)); // frame pixels per crop pixel
  const double bx = -step * tx, by = -step * ty;
  // The columns' taps: warpAffine rounds the offset and the step apart.
  std::vector<Tap> xs(out_size);
  const int x_offset = int(std::lrint(bx * kAbScale)) + kRoundDelta;
  for (int u = 0; u < out_size; ++u)
    xs[u] = tap_of(x_offset + int(std::lrint(step * u * kAbScale)));
  uchar border[4];
  for (int k = 0; k < 4; ++k)
    border[k] = cv::saturate_cast<uchar>(fill[k]);
  // The columns the taps read, [first, last]; those outside the image read
  // as the border value in every row.
  const int first = xs.front().index, last = xs.back().index + 1, width = last - first + 1;
  const int inside_from = std::clamp(0, first, last + 1);
  const int inside_to = std::clamp(image.cols, first, last + 1);
  // A crop that reduces by more than 2 reads its taps directly; one that
  // does not blends each pair of source rows over the columns it reads.
  const bool direct = cn == 3 && width > 2 * out_size;
  // +4: the 4-wide reads of the last column's right tap end one value past it.
  std::vector<int16_t> row(direct ? 0 : size_t(width) * cn + 4, 0);
  for (int c = first; c <= last && !direct; ++c)
    if (c < inside_from || c >= inside_to)
      for (int k = 0; k < cn; ++k)
        row[size_t(c - first) * cn + k] = int16_t(kSteps * border[k]);
  for (int v = 0; v < out_size; ++v) {
    const Tap y = tap_of(int(std::lrint((step * v + by) * kAbScale)) + kRoundDelta);
    const auto image_row = [&](int r) {
      return r >= 0 && r < image.rows ? image.ptr<uchar>(r) : nullptr;
    };
    const uchar* a = image_row(y.index);
    const uchar* b = image_row(y.index + 1);
    float* o = out.ptr<float>(v);
    if (a == nullptr && b == nullptr) { // above or below the image: the border value
      for (int u = 0; u < out_size; ++u)
        std::copy_n(border, cn, o + u * cn);
      continue;
    }
    if (direct) {
      direct_row(image, a, b, y.weight, xs, border, o);
      continue;
    }
    if (inside_to > inside_from)
      blend_rows(a != nullptr ? a + size_t(inside_from) * cn : nullptr,
                 b != nullptr ? b + size_t(inside_from) * cn : nullptr, y.weight, border, cn,
                 (inside_to - inside_from) * cn, row.data() + size_t(inside_from - first) * cn);
    int u = 0;
#if defined(__SSE2__)
    if (cn == 3)
      for (; u + 1 < out_size; ++u) {
        const int16_t* r = row.data() + 3 * (xs[u].index - first);
        store_column_blend(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(r)),
                           _mm_loadl_epi64(reinterpret_cast<const __m128i*>(r + 3)), xs[u].weight,
                           o + 3 * u);
      }
#endif
    for (; u < out_size; ++u) {
      const int16_t* r = row.data() + size_t(xs[u].index - first) * cn;
      for (int k = 0; k < cn; ++k)
        o[u * cn + k] = float(column_value(r[k], r[cn + k], xs[u].weight));
    }
  }
}

} // namespace motiontrack
