#include "pipeline/motion/fast_corners.h"

#include <algorithm>
#include <cstdint>
#include <cstring>

#include <opencv2/features2d.hpp>

#include "pipeline/common/cpu_features.h"
#include "pipeline/motion/fast_corners_kernels.h"

namespace motiontrack {

namespace {

using namespace fast_corners_detail;

// Kept when it beats all 8 neighbours (cv::FAST's rule: equal scores
// suppress each other).
bool is_local_maximum(const unsigned char* s, int cols) {
  const int v = s[0];
  return v > s[-1] && v > s[1] && v > s[-cols - 1] && v > s[-cols] && v > s[-cols + 1] &&
         v > s[cols - 1] && v > s[cols] && v > s[cols + 1];
}

} // namespace

void FastCorners::detect(const cv::Mat& grey, int threshold, std::vector<cv::KeyPoint>& keypoints) {
  CV_Assert(grey.type() == CV_8UC1);
  threshold = std::clamp(threshold, 0, 255);
  if (!cpu_has_avx2()) {
    cv::FAST(grey, keypoints, threshold, true);
    return;
  }
  keypoints.clear();
  const int rows = grey.rows, cols = grey.cols;
  if (rows < 7 || cols < 7)
    return;
  // Scores of every pixel at least 3 from the edges; 0 elsewhere.
  scores_.assign(size_t(rows) * cols, 0);
  const long stride = long(grey.step);
  const int n = cols - 6;
  for (int y = 3; y < rows - 3; ++y) {
    const unsigned char* p = grey.ptr<unsigned char>(y) + 3;
    unsigned char* out = scores_.data() + size_t(y) * cols + 3;
    int x = 0;
#if defined(MOTIONTRACK_AVX2_KERNELS)
    x = fast_scores_avx2(p, stride, threshold, n, out);
#endif
    for (; x < n; ++x)
      out[x] = fast_score(p + x, stride, threshold);
  }
  // Non-maximum suppression, visiting only the corners: eight scores a
  // word, a bit for each non-zero byte.
  constexpr std::uint64_t kLow7 = 0x7f7f7f7f7f7f7f7full, kHigh = 0x8080808080808080ull;
  for (int y = 3; y < rows - 3; ++y) {
    const unsigned char* row = scores_.data() + size_t(y) * cols;
    for (int x0 = 3; x0 < cols - 3; x0 += 8) {
      std::uint64_t word;
      std::memcpy(&word, row + x0, 8); // within the buffer: 3 rows follow
      std::uint64_t nonzero = (((word & kLow7) + kLow7) | word) & kHigh;
      while (nonzero != 0) {
        const int x = x0 + __builtin_ctzll(nonzero) / 8;
        nonzero &= nonzero - 1;
        if (x >= cols - 3)
          break; // the border, or the next row
        if (is_local_maximum(row + x, cols))
          keypoints.emplace_back(float(x), float(y), 7.f, -1.f, float(row[x]));
      }
    }
  }
}

} // namespace motiontrack
