#include "pipeline/crop.h"

#include <opencv2/imgproc.hpp>

namespace motiontrack {

cv::Mat crop_square(const cv::Mat& image, cv::Point2d centre, double side, int out_size,
                    const cv::Scalar& fill) {
  const double s = out_size / side;
  // Output pixel (u, v) samples frame point centre + ((u, v) − (out−1)/2) / s.
  const double half = (out_size - 1) / 2.0;
  cv::Matx23d A(s, 0, half - s * centre.x, 0, s, half - s * centre.y);
  cv::Mat out;
  cv::warpAffine(image, out, A, cv::Size(out_size, out_size), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 fill);
  return out;
}

} // namespace motiontrack
