#include "pipeline/crop.h"

#include <opencv2/imgproc.hpp>

#include "pipeline/buffer_pool.h"

namespace motiontrack {

cv::Mat crop_square(const cv::Mat& image, cv::Point2d centre, double side, int out_size,
                    const cv::Scalar& fill) {
  const double s = out_size / side;
  // Output pixel (u, v) samples frame point centre + ((u, v) − (out−1)/2) / s.
  const double half = (out_size - 1) / 2.0;
  cv::Matx23d A(s, 0, half - s * centre.x, 0, s, half - s * centre.y);
  // A detection worker crops a few times per target-frame, always at the
  // same sizes: its buffers are used again (pipeline/buffer_pool.h).
  thread_local BufferPool crops(4);
  cv::Mat out = crops.acquire(cv::Size(out_size, out_size), image.type());
  cv::warpAffine(image, out, A, cv::Size(out_size, out_size), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 fill);
  return out;
}

} // namespace motiontrack
