#include "pipeline/mask/mask_segmenter.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/edge_filter.hpp>

#include "pipeline/common/downscale.h"

namespace motiontrack {

MaskMethod parse_mask_method(const std::string& name) {
  if (name == "colour" || name == "color")
    return MaskMethod::Colour;
  if (name == "grabcut")
    return MaskMethod::GrabCut;
  throw std::invalid_argument("unknown mask method '" + name + "' (colour | grabcut)");
}

const char* mask_method_name(MaskMethod m) {
  return m == MaskMethod::Colour ? "colour" : "grabcut";
}

cv::Rect mask_rect(const Box& b) {
  return {int(std::lround(b.x)), int(std::lround(b.y)), int(std::lround(b.w)),
          int(std::lround(b.h))};
}

namespace {

constexpr double kSameColours = 0.95;

// The box and its ring, downscaled: `patch` (BGR) and the box inside it.
struct Framing {
  cv::Rect target, roi; // frame pixels
  cv::Mat patch;
  cv::Rect inner; // patch pixels
};

Framing frame_box(const cv::Mat& bgr, const cv::Rect& target, double context, int max_side,
                  bool fast) {
  Framing f;
  f.target = target;
  const cv::Rect frame({}, bgr.size());
  const int mx = int(target.width * context) + 2, my = int(target.height * context) + 2;
  f.roi =
      cv::Rect(target.x - mx, target.y - my, target.width + 2 * mx, target.height + 2 * my) & frame;
  const double scale = std::min(1.0, double(max_side) / std::max(target.width, target.height));
  // GrabCut's patch as it always was (INTER_AREA); the colour method's by
  // halvings, several times cheaper for a large box.
  if (fast)
    downscale(bgr(f.roi), f.patch, scale);
  else
    cv::resize(bgr(f.roi), f.patch, cv::Size(), scale, scale, cv::INTER_AREA);
  f.inner = cv::Rect(
      cv::Point(int((target.x - f.roi.x) * scale), int((target.y - f.roi.y) * scale)),
      cv::Size(std::max(1, int(target.width * scale)), std::max(1, int(target.height * scale))));
  f.inner &= cv::Rect({}, f.patch.size());
  return f;
}

cv::Mat grabcut_patch(const Framing& f, const MaskParams& p) {
  cv::Mat labels(f.patch.size(), CV_8U, cv::Scalar(cv::GC_BGD));
  cv::Mat bgd, fgd;
  // GrabCut seeds its colour models with k-means on OpenCV's per-thread
  // RNG: reseeded here, so that a mask does not depend on which worker
  // computed it, or on what that worker computed before.
  // (Unsigned arithmetic: the hash of a far-off box must not overflow an int.)
  cv::theRNG().state = 0x9E3779B97F4A7C15ull ^ (uint64_t(uint32_t(f.target.x)) * 73856093u ^
                                                uint64_t(uint32_t(f.target.y)) * 19349663u);
  cv::grabCut(f.patch, labels, f.inner, bgd, fgd, p.iterations, cv::GC_INIT_WITH_RECT);
  return (labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD);
}

// The colour classifier. Histograms of quantised BGR: the background's from
// the ring, the target's from the box, weighted by a position prior (1 at
// the centre, 0.5 at the corners: a box's corners are mostly background);
// then P(target | colour, position), smoothed with the patch as the guide.
cv::Mat colour_patch(const Framing& f, const MaskParams& p) {
  const cv::Mat& patch = f.patch;
  const cv::Rect& in = f.inner;
  const int bits = std::clamp(p.colour_bits, 1, 6), shift = 8 - bits, bins = 1 << (3 * bits);
  cv::Mat bin(patch.size(), CV_16U);
  for (int y = 0; y < patch.rows; ++y) {
    const auto* s = patch.ptr<cv::Vec3b>(y);
    auto* d = bin.ptr<uint16_t>(y);
    for (int x = 0; x < patch.cols; ++x)
      d[x] = uint16_t(((s[x][0] >> shift) << (2 * bits)) | ((s[x][1] >> shift) << bits) |
                      (s[x][2] >> shift));
  }
  // The position weight inside the box: 1 - r²/2 on the box's ellipse.
  cv::Mat weight(in.size(), CV_32F);
  const double cx = in.width / 2.0, cy = in.height / 2.0;
  for (int y = 0; y < in.height; ++y) {
    auto* w = weight.ptr<float>(y);
    const double dy = (y + 0.5 - cy) / cy;
    for (int x = 0; x < in.width; ++x) {
      const double dx = (x + 0.5 - cx) / cx;
      w[x] = float(std::max(0.0, 1.0 - 0.5 * (dx * dx + dy * dy)));
    }
  }
  std::vector<float> background(size_t(bins), 0.f), target(size_t(bins), 0.f);
  double n_background = 0;
  for (int y = 0; y < patch.rows; ++y) {
    const auto* b = bin.ptr<uint16_t>(y);
    const bool row_in = y >= in.y && y < in.br().y;
    for (int x = 0; x < patch.cols; ++x)
      if (!row_in || x < in.x || x >= in.br().x)
        background[b[x]] += 1, n_background += 1;
  }
  if (n_background == 0)
    return {};
  const float eps = 1e-3f / float(bins);
  for (float& v : background)
    v = float(v / n_background) + eps;

  cv::Mat prob(patch.size(), CV_32F, cv::Scalar(0)), mask;
  for (int pass = 0; pass < std::max(1, p.colour_passes); ++pass) {
    std::fill(target.begin(), target.end(), 0.f);
    double n_target = 0;
    for (int y = 0; y < in.height; ++y) {
      const auto* b = bin.ptr<uint16_t>(in.y + y) + in.x;
      const auto* w = weight.ptr<float>(y);
      const uchar* m = pass ? mask.ptr<uchar>(in.y + y) + in.x : nullptr;
      for (int x = 0; x < in.width; ++x) {
        const float v = m ? (m[x] ? 1.f : 0.f) : w[x];
        target[b[x]] += v, n_target += v;
      }
    }
    if (n_target <= 0)
      break;
    for (float& v : target)
      v = float(v / n_target) + eps;
    // Nothing stands out: the box's colours are the ring's (Bhattacharyya
    // coefficient near 1; a target filling a fifth of the box gives 0.89).
    // The prior alone would cut an ellipse: the box is the answer.
    if (pass == 0) {
      double overlap = 0;
      for (size_t i = 0; i < target.size(); ++i)
        overlap += std::sqrt(double(target[i]) * background[i]);
      if (overlap > kSameColours)
        return {};
    }
    for (int y = 0; y < in.height; ++y) {
      const auto* b = bin.ptr<uint16_t>(in.y + y) + in.x;
      const auto* w = weight.ptr<float>(y);
      auto* out = prob.ptr<float>(in.y + y) + in.x;
      for (int x = 0; x < in.width; ++x) {
        // w in [0.5, 1] → prior in [0.5 - spread/2, 0.5 + spread/2].
        const float prior = float(0.5 + p.prior_spread * (w[x] - 0.75) * 2.0);
        const float t = prior * target[b[x]], g = (1 - prior) * background[b[x]];
        out[x] = t / (t + g);
      }
    }
    cv::Mat smooth;
    if (p.guided_radius > 0)
      cv::ximgproc::guidedFilter(patch, prob, smooth, p.guided_radius, p.guided_eps, -1);
    else
      smooth = prob;
    mask = smooth > 0.5f;
  }
  return mask;
}

} // namespace

cv::Mat segment_in_box(const cv::Mat& bgr, const Box& box, const MaskParams& p) {
  const cv::Rect target = mask_rect(box);
  const cv::Rect frame({}, bgr.size());
  if (target.width < 2 || target.height < 2 || (target & frame).empty())
    return {};
  const bool colour = p.method == MaskMethod::Colour;
  const Framing f = frame_box(bgr, target, p.context, colour ? p.colour_side : p.max_side, colour);
  // A box touching the frame's edge leaves no background ring: there is
  // then no background sample and the box itself is the best answer.
  if (f.inner.width >= f.patch.cols - 1 && f.inner.height >= f.patch.rows - 1)
    return cv::Mat(target.size(), CV_8U, cv::Scalar(255));
  const cv::Mat fg = colour ? colour_patch(f, p) : grabcut_patch(f, p);
  cv::Mat out(target.size(), CV_8U, cv::Scalar(0));
  const cv::Rect visible = target & frame;
  if (!fg.empty()) {
    cv::Mat up;
    cv::resize(fg, up, f.roi.size(), 0, 0, cv::INTER_NEAREST);
    up(visible - f.roi.tl()).copyTo(out(visible - target.tl()));
  }
  if (cv::countNonZero(out) < p.min_fill * double(visible.area()))
    out(visible - target.tl()).setTo(255);
  return out;
}

} // namespace motiontrack
