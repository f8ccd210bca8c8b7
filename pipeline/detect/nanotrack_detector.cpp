// NanoTrack post-processing follows upstream nano_tracker.py (SiamBAN style):
// softmax score, point grid of stride 16 centred on the crop, (l, t, r, b)
// box regression, scale and aspect penalties against the expected size, a
// cosine window mixed in by window_influence, and the size smoothed by
// lr·penalty·score. Written from the algorithm description; see
// models/README.md for the models and their parameters.
#include "pipeline/detect/nanotrack_detector.h"

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "pipeline/detect/crop.h"
#include "pipeline/detect/model_files.h"
#include "pipeline/detect/nanotrack_nets.h"
#include "pipeline/detect/onnx/xnnpack_program.h"
#include "pipeline/detect/score_window.h"
#include "pipeline/detect/search_region.h"

namespace motiontrack {
namespace {

constexpr int kTemplateSize = 127;
constexpr int kSearchSize = 255;
constexpr int kStride = 16;

struct NanoTemplate final : TargetTemplate {
  cv::Mat feature;     // the backbone's output for the template crop, in the backend's layout
  std::string backend; // the backend that made it: only that one can read it
};

struct Tuning {
  double window_influence, penalty_k, lr;
};

double change(double r) {
  return std::max(r, 1.0 / r);
}

cv::Point2d to_pixel_index(cv::Point2d p) {
  return {p.x - 0.5, p.y - 0.5};
}

class NanoTrackDetector final : public Detector {
public:
  explicit NanoTrackDetector(const DetectorParams& params) : kind_(params.kind) {
    namespace fs = std::filesystem;
    const fs::path dir(params.model_dir);
    if (params.model_dir.empty())
      throw std::runtime_error("NanoTrack: no model folder given (--models or MOTIONTRACK_MODELS)");
    nets_ = make_nets(dir, params.backend);

    const Tuning upstream = kind_ == DetectorKind::NanoTrackV3 ? Tuning{0.455, 0.138, 0.348}
                                                               : Tuning{0.490, 0.150, 0.385};
    tuning_ = {params.window_influence >= 0 ? params.window_influence : upstream.window_influence,
               params.penalty_k >= 0 ? params.penalty_k : upstream.penalty_k,
               params.lr >= 0 ? params.lr : upstream.lr};
    probe(dir);
  }

  std::string name() const override { return to_string(kind_); }
  std::string backend() const override { return nets_->backend(); }

  double standard_crop_side(cv::Size2d t) const override {
    return context_side(t.width, t.height) * kSearchSize / kTemplateSize;
  }

  std::unique_ptr<TargetTemplate> make_template(const DetectorFrame& frame,
                                                const Box& box) override {
    const double s_z = context_side(box.w, box.h);
    cv::Mat crop; // float, the 8-bit crop's values, as the search crops are
    crop_square_float(frame.bgr, to_pixel_index(box.centre()), s_z, kTemplateSize, frame.fill,
                      crop);
    auto t = std::make_unique<NanoTemplate>();
    t->feature = nets_->template_features(crop);
    t->backend = nets_->backend();
    return t;
  }

  Detection detect(const DetectorFrame& frame, const TargetTemplate& tmpl,
                   const SearchRequest& req) override {
    const auto& t = static_cast<const NanoTemplate&>(tmpl);
    if (t.backend != nets_->backend())
      throw std::logic_error("NanoTrack: a template made by the " + t.backend +
                             " backend given to the " + nets_->backend() + " one");
    const double pw = req.prior.width, ph = req.prior.height;
    const double s_x = req.crop_side > 0 ? req.crop_side : standard_crop_side(req.prior);
    const double scale = kSearchSize / s_x; // crop pixels per frame pixel
    // Cropped straight into the network's input: the 8-bit crop's values,
    // with no conversion pass.
    cv::Mat crop = nets_->search_input();
    const uchar* input = crop.data;
    crop_square_float(frame.bgr, to_pixel_index(req.centre), s_x, kSearchSize, frame.fill, crop);
    if (crop.data != input)
      throw std::logic_error("NanoTrack: the search crop left the network's input");
    const NanoTrackMaps maps = nets_->search(crop, t.feature);
    const int n = maps.n;
    const int cells = n * n;
    const float* c0 = maps.cls; // [2, n, n]
    const float* c1 = c0 + cells;
    const float* l = maps.loc; // [4, n, n]

    // The window: centred where the caller wants it, in score-map cells.
    const double centre_cell = (n - 1) / 2.0;
    const cv::Point2d wc((req.window_centre.x - req.centre.x) * scale / kStride + centre_cell,
                         (req.window_centre.y - req.centre.y) * scale / kStride + centre_cell);
    const cv::Mat window = hann_window(n, wc, req.window_scale);

    const double ori = -(n / 2) * kStride;
    const double prior_sz = context_side(pw * scale, ph * scale);
    const double prior_ratio = pw / ph;
    int best = -1;
    double best_pscore = -1, best_score = 0, best_penalty = 0;
    double bx = 0, by = 0, bw = 0, bh = 0;
    for (int i = 0; i < cells; ++i) {
      const double score = 1.0 / (1.0 + std::exp(double(c0[i]) - double(c1[i]))); // softmax ch 1
      const double px = ori + kStride * (i % n), py = ori + kStride * (i / n);
      const double x1 = px - l[i], y1 = py - l[cells + i];
      const double x2 = px + l[2 * cells + i], y2 = py + l[3 * cells + i];
      const double w = x2 - x1, h = y2 - y1;
      if (!(w > 0 && h > 0))
        continue;
      const double s_c = change(context_side(w, h) / prior_sz);
      const double r_c = change(prior_ratio / (w / h));
      const double penalty = std::exp(-(r_c * s_c - 1) * tuning_.penalty_k);
      double free = 1.0; // the part of the candidate not inside another target
      if (!req.avoid.empty())
        free = 1.0 - max_fraction_covered(Box::from_centre(req.centre.x + (x1 + x2) / 2 / scale,
                                                           req.centre.y + (y1 + y2) / 2 / scale,
                                                           w / scale, h / scale),
                                          req.avoid);
      const double pscore = penalty * score * free * (1 - tuning_.window_influence) +
                            window.at<float>(i / n, i % n) * tuning_.window_influence;
      if (pscore > best_pscore) {
        best_pscore = pscore, best = i, best_score = score * free, best_penalty = penalty;
        bx = (x1 + x2) / 2, by = (y1 + y2) / 2, bw = w, bh = h;
      }
    }
    Detection d;
    if (best < 0) { // degenerate head output: report nothing found where we looked
      d.box = d.raw = Box::from_centre(req.centre.x, req.centre.y, pw, ph);
      return d;
    }
    const double cx = req.centre.x + bx / scale, cy = req.centre.y + by / scale;
    const double lr = best_penalty * best_score * tuning_.lr;
    double w = pw * (1 - lr) + bw / scale * lr;
    double h = ph * (1 - lr) + bh / scale * lr;
    const double W = frame.bgr.cols, H = frame.bgr.rows;
    w = std::clamp(w, 10.0, std::max(10.0, W));
    h = std::clamp(h, 10.0, std::max(10.0, H));
    d.box = Box::from_centre(std::clamp(cx, 0.0, W), std::clamp(cy, 0.0, H), w, h);
    d.raw = Box::from_centre(cx, cy, bw / scale, bh / scale);
    d.confidence = best_score;
    return d;
  }

private:
  // The backend asked for; "auto" is XNNPACK where it runs the models, else
  // OpenCV DNN on the CPU.
  static std::unique_ptr<NanoTrackNets> make_nets(const std::filesystem::path& dir,
                                                  const std::string& backend) {
    if (backend == "xnnpack")
      return make_xnnpack_nets(dir);
    if (backend == "auto") {
      try {
        return make_xnnpack_nets(dir);
      } catch (const XnnpackError&) {
        return make_opencv_nets(dir, "opencv");
      }
    }
    if (backend == "opencv" || backend == "cpu")
      return make_opencv_nets(dir, "opencv");
    if (backend == "opencl" || backend == "cuda")
      return make_opencv_nets(dir, backend);
    throw std::runtime_error("NanoTrack: unknown backend '" + backend +
                             "' (expected auto, xnnpack, opencv, opencl or cuda)");
  }

  // One dry run, so that a model of the wrong kind fails here, at start-up,
  // with its folder named, instead of in the hot path.
  void probe(const std::filesystem::path& dir) {
    try {
      const cv::Mat img(kSearchSize, kSearchSize, CV_8UC3, cv::Scalar(114, 114, 114));
      const DetectorFrame f = DetectorFrame::from(img);
      const auto t = make_template(f, Box{100, 100, 50, 50});
      SearchRequest q;
      q.centre = q.window_centre = {125, 125};
      q.prior = {50, 50};
      detect(f, *t, q);
    } catch (const std::exception& e) {
      throw std::runtime_error("NanoTrack: models in " + dir.string() +
                               " do not work as a NanoTrack pair: " + e.what());
    }
  }

  DetectorKind kind_;
  Tuning tuning_{};
  // Not thread-safe: these nets belong to the one worker that owns this detector.
  std::unique_ptr<NanoTrackNets> nets_;
};

} // namespace

std::unique_ptr<Detector> make_nanotrack_detector(const DetectorParams& params) {
  return std::make_unique<NanoTrackDetector>(params);
}

std::string resolve_nanotrack_backend(const DetectorParams& params, std::string* why) {
  if (params.backend == "cpu")
    return "opencv";
  if (params.backend == "xnnpack") { // refused here, at start, if it cannot run the models
    make_xnnpack_nets(params.model_dir);
    return "xnnpack";
  }
  if (params.backend != "auto")
    return params.backend;
  try {
    make_xnnpack_nets(params.model_dir);
    if (why)
      *why = "XNNPACK runs the models";
    return "xnnpack";
  } catch (const XnnpackError& e) {
    if (why)
      *why = std::string("XNNPACK not used: ") + e.what();
    return "opencv";
  }
}

} // namespace motiontrack
