#include "pipeline/common/geometry.h"

#include <algorithm>
#include <cmath>

namespace motiontrack {

double iou(const Box& a, const Box& b) {
  if (!a.valid() || !b.valid())
    return 0.0;
  const double ix = std::max(0.0, std::min(a.x + a.w, b.x + b.w) - std::max(a.x, b.x));
  const double iy = std::max(0.0, std::min(a.y + a.h, b.y + b.h) - std::max(a.y, b.y));
  const double inter = ix * iy;
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

double fraction_covered(const Box& a, const Box& b) {
  if (!a.valid() || !b.valid())
    return 0.0;
  const double ix = std::max(0.0, std::min(a.x + a.w, b.x + b.w) - std::max(a.x, b.x));
  const double iy = std::max(0.0, std::min(a.y + a.h, b.y + b.h) - std::max(a.y, b.y));
  return ix * iy / a.area();
}

double max_fraction_covered(const Box& a, const std::vector<Box>& others) {
  double m = 0;
  for (const Box& o : others)
    m = std::max(m, fraction_covered(a, o));
  return m;
}

double fraction_inside(const Box& b, int image_w, int image_h) {
  if (!b.valid())
    return 0.0;
  const double ix = std::max(0.0, std::min(b.x + b.w, double(image_w)) - std::max(b.x, 0.0));
  const double iy = std::max(0.0, std::min(b.y + b.h, double(image_h)) - std::max(b.y, 0.0));
  return ix * iy / b.area();
}

std::optional<Box> clipped_to_frame(const Box& b, int image_w, int image_h) {
  if (!std::isfinite(b.x) || !std::isfinite(b.y) || !std::isfinite(b.w) || !std::isfinite(b.h) ||
      !b.valid())
    return std::nullopt;
  const double x0 = std::max(b.x, 0.0), y0 = std::max(b.y, 0.0);
  const double x1 = std::min(b.x + b.w, double(image_w)), y1 = std::min(b.y + b.h, double(image_h));
  if (!(x1 > x0 && y1 > y0))
    return std::nullopt;
  return Box{x0, y0, x1 - x0, y1 - y0};
}

std::string frame_refusal(const Box& b, int image_w, int image_h) {
  if (clipped_to_frame(b, image_w, image_h))
    return {};
  if (!std::isfinite(b.x) || !std::isfinite(b.y) || !std::isfinite(b.w) || !std::isfinite(b.h))
    return "box has a non-finite coordinate";
  if (!b.valid())
    return "box must have w > 0 and h > 0";
  return "box " + std::to_string(b.x) + "," + std::to_string(b.y) + "," + std::to_string(b.w) +
         "," + std::to_string(b.h) + " is not inside the " + std::to_string(image_w) + "x" +
         std::to_string(image_h) + " frame";
}

cv::Point2d map_point(const cv::Matx33d& H, cv::Point2d p) {
  const double u = H(0, 0) * p.x + H(0, 1) * p.y + H(0, 2);
  const double v = H(1, 0) * p.x + H(1, 1) * p.y + H(1, 2);
  const double w = H(2, 0) * p.x + H(2, 1) * p.y + H(2, 2);
  return {u / w, v / w};
}

double grid_displacement(const cv::Matx33d& A, const cv::Matx33d& B, cv::Size size, bool mean) {
  double worst = 0, sum = 0;
  int n = 0;
  for (int y = 20; y < size.height - 20; y += 40)
    for (int x = 20; x < size.width - 20; x += 40) {
      const double d =
          cv::norm(map_point(A, {double(x), double(y)}) - map_point(B, {double(x), double(y)}));
      worst = std::max(worst, d);
      sum += d, ++n;
    }
  return mean ? (n ? sum / n : 0.0) : worst;
}

std::array<cv::Point2d, 4> corners(const Box& b) {
  return {cv::Point2d{b.x, b.y}, cv::Point2d{b.x + b.w, b.y}, cv::Point2d{b.x + b.w, b.y + b.h},
          cv::Point2d{b.x, b.y + b.h}};
}

Box map_box(const cv::Matx33d& H, const Box& b) {
  const auto c = corners(b);
  std::array<cv::Point2d, 4> m;
  for (int i = 0; i < 4; ++i)
    m[i] = map_point(H, c[i]);
  // Width: mean length of the top and bottom edges; height: of the left and right.
  const double w = (cv::norm(m[1] - m[0]) + cv::norm(m[2] - m[3])) / 2;
  const double h = (cv::norm(m[3] - m[0]) + cv::norm(m[2] - m[1])) / 2;
  const cv::Point2d centre = map_point(H, b.centre());
  return Box::from_centre(centre.x, centre.y, w, h);
}

cv::Matx22d jacobian_at(const cv::Matx33d& H, cv::Point2d p) {
  const double u = H(0, 0) * p.x + H(0, 1) * p.y + H(0, 2);
  const double v = H(1, 0) * p.x + H(1, 1) * p.y + H(1, 2);
  const double w = H(2, 0) * p.x + H(2, 1) * p.y + H(2, 2);
  // d(u/w)/dx = (H00 w - u H20) / w², and likewise for the other entries.
  const double w2 = w * w;
  return {(H(0, 0) * w - u * H(2, 0)) / w2, (H(0, 1) * w - u * H(2, 1)) / w2,
          (H(1, 0) * w - v * H(2, 0)) / w2, (H(1, 1) * w - v * H(2, 1)) / w2};
}

} // namespace motiontrack
