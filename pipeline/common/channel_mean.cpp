#include "pipeline/common/channel_mean.h"

#include "pipeline/common/channel_mean_kernels.h"
#include "pipeline/common/cpu_features.h"

namespace motiontrack {

cv::Scalar bgr_mean(const cv::Mat& bgr) {
  if (bgr.type() != CV_8UC3 || bgr.empty())
    return cv::mean(bgr);
  uint64_t sums[3] = {0, 0, 0};
#if defined(MOTIONTRACK_AVX2_KERNELS)
  const bool avx2 = cpu_has_avx2();
#endif
  // A continuous image is one run of bytes; otherwise each row is.
  const int runs = bgr.isContinuous() ? 1 : bgr.rows;
  const size_t bytes = size_t(bgr.cols) * 3 * (bgr.isContinuous() ? size_t(bgr.rows) : 1);
  for (int r = 0; r < runs; ++r) {
    const unsigned char* p = bgr.ptr<unsigned char>(r);
    size_t done = 0;
#if defined(MOTIONTRACK_AVX2_KERNELS)
    if (avx2)
      done = channel_mean_detail::add_channel_sums_avx2(p, bytes, sums);
#endif
    for (size_t i = done; i < bytes; i += 3) {
      sums[0] += p[i];
      sums[1] += p[i + 1];
      sums[2] += p[i + 2];
    }
  }
  // cv::mean's division: the sums times the reciprocal of the count.
  const double scale = 1.0 / double(bgr.total());
  return {double(sums[0]) * scale, double(sums[1]) * scale, double(sums[2]) * scale, 0};
}

} // namespace motiontrack
