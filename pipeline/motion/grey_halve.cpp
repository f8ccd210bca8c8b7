#include "pipeline/motion/grey_halve.h"

#include <opencv2/imgproc.hpp>

#include "pipeline/common/cpu_features.h"
#include "pipeline/motion/grey_halve_kernels.h"

namespace motiontrack {

namespace {

using namespace grey_halve_detail;

inline int grey_of(const uchar* px) {
  return (px[0] * kB + px[1] * kG + px[2] * kR + (1 << (kShift - 1))) >> kShift;
}

// Output columns [from, to) of one output row, from input rows a and b.
void halve_span(const uchar* a, const uchar* b, uchar* out, int from, int to) {
  for (int x = from; x < to; ++x) {
    const uchar* pa = a + 6 * x;
    const uchar* pb = b + 6 * x;
    out[x] = uchar((grey_of(pa) + grey_of(pa + 3) + grey_of(pb) + grey_of(pb + 3) + 2) >> 2);
  }
}

} // namespace

void grey_halved(const cv::Mat& bgr, cv::Mat& half) {
  CV_Assert(bgr.type() == CV_8UC3 && bgr.cols >= 2 && bgr.rows >= 2);
  if (!cpu_has_avx2()) {
    grey_halved_by_opencv(bgr, half);
    return;
  }
  half.create(bgr.rows / 2, bgr.cols / 2, CV_8UC1);
  for (int y = 0; y < half.rows; ++y) {
    const uchar* a = bgr.ptr<uchar>(2 * y);
    const uchar* b = bgr.ptr<uchar>(2 * y + 1);
    uchar* out = half.ptr<uchar>(y);
    int done = 0;
#if defined(MOTIONTRACK_AVX2_KERNELS)
    done = halve_rows_avx2(a, b, out, half.cols);
#endif
    halve_span(a, b, out, done, half.cols);
  }
}

void grey_halved_by_opencv(const cv::Mat& bgr, cv::Mat& half) {
  CV_Assert(bgr.type() == CV_8UC3 && bgr.cols >= 2 && bgr.rows >= 2);
  cv::Mat grey;
  cv::cvtColor(bgr(cv::Rect(0, 0, bgr.cols & ~1, bgr.rows & ~1)), grey, cv::COLOR_BGR2GRAY);
  cv::resize(grey, half, cv::Size(bgr.cols / 2, bgr.rows / 2), 0, 0, cv::INTER_AREA);
}

} // namespace motiontrack
