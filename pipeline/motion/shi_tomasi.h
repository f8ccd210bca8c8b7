// Shi-Tomasi corners of a grey image: the corners LK follows from each
// reference. The same corners, in the same order, as cv::goodFeaturesToTrack
// with its defaults (3x3 Sobel gradients, a 3x3 block, no Harris): the least
// eigenvalue of the structure tensor at each pixel, the local maxima above
// quality x the best one, strongest first (ties: the later pixel first), none
// nearer than min_distance to a stronger one.
//
// Why our own: most of OpenCV's time goes to general filters and to buffers
// allocated on every call (BENCHMARKS.md, "XNNPACK detector": camera motion
// has the figures). Here the
// gradients, products and block sums are integers held exactly in float, in
// plain loops the compiler vectorises, into buffers kept between calls.
//
// Not thread-safe (the buffers): one per CameraMotion.
#pragma once

#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace motiontrack {

class ShiTomasiCorners {
public:
  // `grey` CV_8UC1 (a view into a larger image is fine: its own pixels only,
  // borders mirrored as OpenCV's BORDER_REFLECT_101); `mask` empty or
  // CV_8UC1 of the same size, corners only where it is non-zero. At most
  // `max_corners` (0: all).
  void detect(const cv::Mat& grey, const cv::Mat& mask, int max_corners, double quality,
              double min_distance, std::vector<cv::Point2f>& corners);

private:
  // The five steps of detect(), each on the buffers below.
  void gradient_products(const cv::Mat& grey);
  void least_eigenvalues(int w, int h);
  bool threshold(const cv::Mat& mask, int w, int h,
                 double quality); // false: the mask allows nothing
  void local_maxima(const cv::Mat& mask, int w, int h);
  void select(int w, int h, int max_corners, double min_distance,
              std::vector<cv::Point2f>& corners);

  std::vector<float> pixels_;          // the grey image in float
  std::vector<float> xx_, xy_, yy_;    // gradient products, one image each
  std::vector<float> vxx_, vxy_, vyy_; // their column sums, one row
  std::vector<float> eig_;             // the least eigenvalue per pixel
  std::vector<float> row_max_;         // its maximum over each pixel's row of three
  std::vector<std::pair<float, int>> candidates_;
  std::vector<std::vector<cv::Point2i>> grid_;
};

} // namespace motiontrack
