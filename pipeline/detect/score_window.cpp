#include "pipeline/detect/score_window.h"

#include <cmath>
#include <vector>

namespace motiontrack {

namespace {
std::vector<float> hann_1d(int n, double c, double scale) {
  std::vector<float> w(n, 0.f);
  const double half = (n - 1) / 2.0 * scale;
  for (int i = 0; i < n; ++i) {
    const double t = (i - c) / half;
    if (std::abs(t) < 1)
      w[i] = float(0.5 + 0.5 * std::cos(CV_PI * t));
  }
  return w;
}
} // namespace

cv::Mat hann_window(int n, cv::Point2d centre_cells, double scale) {
  const auto wx = hann_1d(n, centre_cells.x, scale);
  const auto wy = hann_1d(n, centre_cells.y, scale);
  cv::Mat out(n, n, CV_32F);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      out.at<float>(r, c) = wy[r] * wx[c];
  return out;
}

} // namespace motiontrack
