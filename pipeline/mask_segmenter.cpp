#include "pipeline/mask_segmenter.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace motiontrack {

cv::Rect mask_rect(const Box& b) {
  return {int(std::lround(b.x)), int(std::lround(b.y)), int(std::lround(b.w)),
          int(std::lround(b.h))};
}

cv::Mat segment_in_box(const cv::Mat& bgr, const Box& box, const MaskParams& p) {
  const cv::Rect target = mask_rect(box);
  const cv::Rect frame({}, bgr.size());
  if (target.width < 2 || target.height < 2 || (target & frame).empty())
    return {};
  const int mx = int(target.width * p.context) + 2, my = int(target.height * p.context) + 2;
  const cv::Rect roi =
      cv::Rect(target.x - mx, target.y - my, target.width + 2 * mx, target.height + 2 * my) & frame;
  const double scale = std::min(1.0, double(p.max_side) / std::max(target.width, target.height));
  cv::Mat patch;
  cv::resize(bgr(roi), patch, cv::Size(), scale, scale, cv::INTER_AREA);
  cv::Rect inner(
      cv::Point(int((target.x - roi.x) * scale), int((target.y - roi.y) * scale)),
      cv::Size(std::max(1, int(target.width * scale)), std::max(1, int(target.height * scale))));
  inner &= cv::Rect({}, patch.size());
  cv::Mat labels(patch.size(), CV_8U, cv::Scalar(cv::GC_BGD));
  cv::Mat bgd, fgd;
  // A box touching the frame's edge leaves no background ring: GrabCut then
  // has no background sample and the box itself is the best answer.
  if (inner.width >= patch.cols - 1 && inner.height >= patch.rows - 1) {
    cv::Mat full(target.size(), CV_8U, cv::Scalar(255));
    return full;
  }
  // GrabCut seeds its colour models with k-means on OpenCV's per-thread
  // RNG: reseeded here, so that a mask does not depend on which worker
  // computed it, or on what that worker computed before.
  // (Unsigned arithmetic: the hash of a far-off box must not overflow an int.)
  cv::theRNG().state = 0x9E3779B97F4A7C15ull ^ (uint64_t(uint32_t(target.x)) * 73856093u ^
                                                uint64_t(uint32_t(target.y)) * 19349663u);
  cv::grabCut(patch, labels, inner, bgd, fgd, p.iterations, cv::GC_INIT_WITH_RECT);
  cv::Mat fg = (labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD);
  cv::Mat up;
  cv::resize(fg, up, roi.size(), 0, 0, cv::INTER_NEAREST);
  cv::Mat out(target.size(), CV_8U, cv::Scalar(0));
  const cv::Rect visible = target & frame;
  up(visible - roi.tl()).copyTo(out(visible - target.tl()));
  if (cv::countNonZero(out) < p.min_fill * double(visible.area()))
    out(visible - target.tl()).setTo(255);
  return out;
}

} // namespace motiontrack
