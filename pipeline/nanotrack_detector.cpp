// NanoTrack post-processing follows upstream nano_tracker.py (SiamBAN style):
// softmax score, point grid of stride 16 centred on the crop, (l, t, r, b)
// box regression, scale and aspect penalties against the expected size, a
// cosine window mixed in by window_influence, and the size smoothed by
// lr·penalty·score. Written from the algorithm description; see
// ../shared/models/README.md for the models and their parameters.
#include "pipeline/nanotrack_detector.h"

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/crop.h"
#include "pipeline/model_files.h"
#include "pipeline/score_window.h"
#include "pipeline/search_region.h"

namespace motiontrack {
namespace {

constexpr int kTemplateSize = 127;
constexpr int kSearchSize = 255;
constexpr int kStride = 16;

struct NanoTemplate final : TargetTemplate {
  cv::Mat feature; // [1, C, 8, 8] backbone output for the template crop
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
    backbone_ = load(dir / "backbone.onnx");
    const fs::path head = nanotrack_head_file(dir);
    head_ = load(head.empty() ? dir / "upstream-head.onnx" : head);
    for (cv::dnn::Net* net : {&backbone_, &head_})
      set_backend(*net, params.backend);

    const Tuning upstream = kind_ == DetectorKind::NanoTrackV3 ? Tuning{0.455, 0.138, 0.348}
                                                               : Tuning{0.490, 0.150, 0.385};
    tuning_ = {params.window_influence >= 0 ? params.window_influence : upstream.window_influence,
               params.penalty_k >= 0 ? params.penalty_k : upstream.penalty_k,
               params.lr >= 0 ? params.lr : upstream.lr};
    probe(dir);
  }

  std::string name() const override { return to_string(kind_); }

  double standard_crop_side(cv::Size2d t) const override {
    return context_side(t.width, t.height) * kSearchSize / kTemplateSize;
  }

  std::unique_ptr<TargetTemplate> make_template(const DetectorFrame& frame,
                                                const Box& box) override {
    const double s_z = context_side(box.w, box.h);
    const cv::Mat crop =
        crop_square(frame.bgr, to_pixel_index(box.centre()), s_z, kTemplateSize, frame.fill);
    auto t = std::make_unique<NanoTemplate>();
    t->feature = backbone(crop).clone(); // the net reuses its output buffer
    return t;
  }

  Detection detect(const DetectorFrame& frame, const TargetTemplate& tmpl,
                   const SearchRequest& req) override {
    const auto& zf = static_cast<const NanoTemplate&>(tmpl).feature;
    const double pw = req.prior.width, ph = req.prior.height;
    const double s_x = req.crop_side > 0 ? req.crop_side : standard_crop_side(req.prior);
    const double scale = kSearchSize / s_x; // crop pixels per frame pixel
    const cv::Mat crop =
        crop_square(frame.bgr, to_pixel_index(req.centre), s_x, kSearchSize, frame.fill);
    const cv::Mat xf = backbone(crop);

    head_.setInput(zf, "input1");
    head_.setInput(xf, "input2");
    std::vector<cv::Mat> outs;
    head_.forward(outs, std::vector<cv::String>{"output1", "output2"});
    const cv::Mat& cls = outs[0]; // [1, 2, n, n]
    const cv::Mat& loc = outs[1]; // [1, 4, n, n]
    const int n = cls.size[2];
    const int cells = n * n;
    const float* c0 = cls.ptr<float>();
    const float* c1 = c0 + cells;
    const float* l = loc.ptr<float>();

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
  static cv::dnn::Net load(const std::filesystem::path& file) {
    if (!std::filesystem::is_regular_file(file))
      throw std::runtime_error("NanoTrack: model file not found: " + file.string());
    try {
      const std::string bytes = read_onnx_for_opencv(file);
      cv::dnn::Net net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
      if (net.empty())
        throw std::runtime_error("empty network");
      return net;
    } catch (const std::exception& e) {
      throw std::runtime_error("NanoTrack: cannot load model " + file.string() + ": " + e.what());
    }
  }

  static void set_backend(cv::dnn::Net& net, const std::string& backend) {
    if (backend == "cpu") {
      net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
      net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    } else if (backend == "opencl") {
      net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
      net.setPreferableTarget(cv::dnn::DNN_TARGET_OPENCL);
    } else if (backend == "cuda") {
      net.setPreferableBackend(cv::dnn::DNN_BACKEND_CUDA);
      net.setPreferableTarget(cv::dnn::DNN_TARGET_CUDA);
    } else {
      throw std::runtime_error("NanoTrack: unknown DNN backend '" + backend +
                               "' (expected cpu, opencl or cuda)");
    }
  }

  cv::Mat backbone(const cv::Mat& crop) {
    backbone_.setInput(
        cv::dnn::blobFromImage(crop, 1.0, cv::Size(), cv::Scalar(), false, false, CV_32F), "input");
    return backbone_.forward();
  }

  // One dry run, so that a model of the wrong kind fails here, at start-up,
  // with its folder named, instead of in the hot path.
  void probe(const std::filesystem::path& dir) {
    try {
      const cv::Mat img(kSearchSize, kSearchSize, CV_8UC3, cv::Scalar(114, 114, 114));
      const DetectorFrame f = DetectorFrame::from(img);
      const auto t = make_template(f, Box{100, 100, 50, 50});
      const auto& zf = static_cast<const NanoTemplate&>(*t).feature;
      if (zf.dims != 4 || zf.size[2] != 8 || zf.size[3] != 8)
        throw std::runtime_error("backbone gives a template feature that is not [1,C,8,8]");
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
  cv::dnn::Net backbone_, head_;
};

} // namespace

std::unique_ptr<Detector> make_nanotrack_detector(const DetectorParams& params) {
  return std::make_unique<NanoTrackDetector>(params);
}

} // namespace motiontrack
