#include "pipeline/common/downscale.h"

#include <opencv2/imgproc.hpp>

namespace motiontrack {

void downscale(const cv::Mat& src, cv::Mat& dst, double scale) {
  if (scale >= 1.0 || src.empty()) {
    dst = src;
    return;
  }
  cv::Mat img = src;
  double rest = scale; // what is left to do after the halvings
  while (rest <= 0.5 && img.cols >= 4 && img.rows >= 4) {
    cv::Mat half;
    // An odd last row or column is dropped: the halving stays exact.
    cv::resize(img(cv::Rect(0, 0, img.cols & ~1, img.rows & ~1)), half,
               cv::Size(img.cols / 2, img.rows / 2), 0, 0, cv::INTER_AREA);
    img = half;
    rest *= 2;
  }
  if (rest < 1.0)
    cv::resize(img, dst, cv::Size(), rest, rest, cv::INTER_LINEAR);
  else
    dst = img;
}

} // namespace motiontrack
