#include "pipeline/detect/ncc_detector.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "pipeline/detect/crop.h"
#include "pipeline/detect/score_window.h"
#include "pipeline/detect/search_region.h"

namespace motiontrack {
namespace {

// Templates are resampled so that sqrt(w·h) = kCanonical pixels: matching
// cost is then independent of the target's size in the frame.
constexpr double kCanonical = 32.0;
constexpr std::array<double, 3> kScales{1 / 1.04, 1.0, 1.04};
constexpr double kWindowInfluence = 0.35;
constexpr double kScalePenalty = 0.97; // score factor for a scale change
constexpr double kLearningRate = 0.3;

struct NccTemplate final : TargetTemplate {
  cv::Mat patch; // CV_8U grey, canonical size
};

class NccDetector final : public Detector {
public:
  std::string name() const override { return "ncc"; }

  double standard_crop_side(cv::Size2d t) const override {
    return 2.0 * context_side(t.width, t.height);
  }

  std::unique_ptr<TargetTemplate> make_template(const DetectorFrame& frame,
                                                const Box& box) override {
    const double c = kCanonical / std::sqrt(std::max(1.0, box.w * box.h));
    const cv::Size size(std::max(8, int(std::lround(box.w * c))),
                        std::max(8, int(std::lround(box.h * c))));
    cv::Mat grey;
    cv::cvtColor(frame.bgr, grey, cv::COLOR_BGR2GRAY);
    const cv::Matx23d A(c, 0, (size.width - 1) / 2.0 - c * (box.cx() - 0.5), 0, c,
                        (size.height - 1) / 2.0 - c * (box.cy() - 0.5));
    auto t = std::make_unique<NccTemplate>();
    cv::warpAffine(grey, t->patch, A, size, cv::INTER_AREA, cv::BORDER_REPLICATE);
    return t;
  }

  Detection detect(const DetectorFrame& frame, const TargetTemplate& tmpl,
                   const SearchRequest& req) override {
    const auto& patch = static_cast<const NccTemplate&>(tmpl).patch;
    const double side = req.crop_side > 0 ? req.crop_side : standard_crop_side(req.prior);
    const double c = kCanonical / std::sqrt(std::max(1.0, req.prior.width * req.prior.height));
    const int out = std::max(patch.cols, patch.rows) + int(std::lround(side * c));
    cv::Mat grey;
    cv::cvtColor(
        crop_square(frame.bgr, {req.centre.x - 0.5, req.centre.y - 0.5}, out / c, out, frame.fill),
        grey, cv::COLOR_BGR2GRAY);

    Detection d;
    d.box = d.raw = Box::from_centre(req.centre.x, req.centre.y, req.prior.width, req.prior.height);
    double best = -2;
    for (const double s : kScales) {
      cv::Mat t;
      cv::resize(patch, t, cv::Size(), s, s, cv::INTER_LINEAR);
      if (t.cols >= grey.cols || t.rows >= grey.rows || t.cols < 4 || t.rows < 4)
        continue;
      cv::Mat resp;
      cv::matchTemplate(grey, t, resp, cv::TM_CCOEFF_NORMED);
      // The window in response cells: cell (0, 0) puts the template's centre
      // at crop pixel ((t.cols − 1)/2, (t.rows − 1)/2).
      const cv::Point2d crop_centre((out - 1) / 2.0, (out - 1) / 2.0);
      const cv::Point2d wc(
          (req.window_centre.x - req.centre.x) * c + crop_centre.x - (t.cols - 1) / 2.0,
          (req.window_centre.y - req.centre.y) * c + crop_centre.y - (t.rows - 1) / 2.0);
      const int n = std::max(resp.cols, resp.rows);
      const cv::Mat win =
          hann_window(n, wc, req.window_scale)(cv::Rect(0, 0, resp.cols, resp.rows));
      const double sp = s == 1.0 ? 1.0 : kScalePenalty;
      for (int r = 0; r < resp.rows; ++r) {
        for (int k = 0; k < resp.cols; ++k) {
          double score = std::max(0.f, resp.at<float>(r, k));
          const double px = k + (t.cols - 1) / 2.0, py = r + (t.rows - 1) / 2.0;
          const double cx = req.centre.x + (px - crop_centre.x) / c;
          const double cy = req.centre.y + (py - crop_centre.y) / c;
          const double rw = t.cols / c * req.prior.width / (patch.cols / c);
          const double rh = t.rows / c * req.prior.height / (patch.rows / c);
          const Box cand = Box::from_centre(cx, cy, rw, rh);
          if (!req.avoid.empty())
            score *= 1.0 - max_fraction_covered(cand, req.avoid);
          const double p =
              sp * score * (1 - kWindowInfluence) + win.at<float>(r, k) * kWindowInfluence;
          if (p <= best)
            continue;
          best = p;
          d.raw = cand;
          d.confidence = score;
        }
      }
    }
    const double lr = kLearningRate * d.confidence;
    d.box = Box::from_centre(d.raw.cx(), d.raw.cy(), req.prior.width * (1 - lr) + d.raw.w * lr,
                             req.prior.height * (1 - lr) + d.raw.h * lr);
    return d;
  }
};

} // namespace

std::unique_ptr<Detector> make_ncc_detector(const DetectorParams&) {
  return std::make_unique<NccDetector>();
}

} // namespace motiontrack
