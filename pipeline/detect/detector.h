// The detector interface: what the tracker asks of a Siamese (or any
// template) detector. One search in, one box and a confidence out.
//
// Threading: a Detector owns its network and scratch buffers and is NOT
// thread-safe; give each worker thread its own instance (create() again).
// Templates are plain data: one made by any instance can be used by all
// instances of the same kind, from any thread, at the same time.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/common/channel_mean.h"
#include "pipeline/common/geometry.h"

namespace motiontrack {

// A frame as the detector sees it: the BGR image and the colour used to pad
// crops that leave the image (NanoTrack pads with the per-channel mean).
struct DetectorFrame {
  cv::Mat bgr;
  cv::Scalar fill;
  static DetectorFrame from(const cv::Mat& bgr) { return {bgr, bgr_mean(bgr)}; }
};

// Where to look. The crop is a square of side `crop_side` frame pixels around
// `centre`; `prior` is the size expected for the target (the scale and
// aspect-ratio penalties compare candidates with it). The score-map prior is
// a cosine window centred on `window_centre` whose width is `window_scale`
// times the standard one (1 = the detector's own window over the whole crop).
struct SearchRequest {
  cv::Point2d centre;
  double crop_side = 0; // 0: the detector's standard crop for `prior`
  cv::Size2d prior;
  cv::Point2d window_centre;
  double window_scale = 1.0;
  // Other tracked targets of the stream (frame pixels): a candidate lying
  // mostly inside one of them is most likely that target, a look-alike
  // distractor or an occluder in front; its score is scaled by the fraction
  // of it left outside them, and so is the reported confidence.
  std::vector<Box> avoid;
  // More searches, each with the detector's own window over a crop of side
  // `crop_side` (0: the standard one) around `centre`, for a target of size
  // `prior`: the plain detector's search around the last output where the
  // motion model moved this one away from it, and a lost target's wider and
  // scanning searches. search() runs them all and keeps the best-scoring
  // answer that lies elsewhere (overlap with this search's answer below
  // `extra_max_overlap`), scores above this search's and above its own
  // `min_score`: more searches may add hypotheses, never take this one's away.
  struct Extra {
    cv::Point2d centre;
    cv::Size2d prior;
    double crop_side = 0;
    double min_score = 0;
  };
  std::vector<Extra> extras;
  double extra_max_overlap = 0.5;
};

struct Detection {
  Box box;               // the detector's output, size already smoothed by it
  Box raw;               // the best candidate before any size smoothing
  double confidence = 0; // the raw classification score of the chosen candidate
  cv::Mat mask;          // optional: CV_8U within `box`; empty when the detector has none
  int from_extra = -1;   // which of the request's extra searches gave this answer; -1: none
};

// Per-target appearance model, opaque to the tracker.
struct TargetTemplate {
  virtual ~TargetTemplate() = default;
};

enum class DetectorKind { NanoTrackV2, NanoTrackV3, Ncc };

struct DetectorParams {
  DetectorKind kind = DetectorKind::NanoTrackV2;
  std::string model_dir; // backbone.onnx and (upstream-)head.onnx (NanoTrack only)
  // NanoTrack only: auto | xnnpack | opencv | opencl | cuda. auto is XNNPACK
  // where it converts the models (it does both shipped ones), else OpenCV
  // DNN on the CPU; opencv, opencl and cuda are OpenCV DNN's targets. "cpu"
  // is the old name of opencv.
  std::string backend = "auto";
  // NanoTrack post-processing; negative = the model's upstream value.
  double window_influence = -1, penalty_k = -1, lr = -1;
};

class Detector {
public:
  virtual ~Detector() = default;
  virtual std::string name() const = 0;
  // What runs the network ("xnnpack", "opencv", ...); "" for a detector without one.
  virtual std::string backend() const { return {}; }
  // The standard search crop side for a target of this size (frame pixels).
  virtual double standard_crop_side(cv::Size2d target) const = 0;
  virtual std::unique_ptr<TargetTemplate> make_template(const DetectorFrame& frame,
                                                        const Box& box) = 0;
  virtual Detection detect(const DetectorFrame& frame, const TargetTemplate& tmpl,
                           const SearchRequest& request) = 0;

  // Throws std::runtime_error naming the file and what is wrong when a
  // model is missing or cannot be loaded.
  static std::unique_ptr<Detector> create(const DetectorParams& params);
};

// What the tracker's request asks: the detector on the request's search and
// on each of its extra searches, the best answer kept (SearchRequest::extras).
// The one entry point of the tracking loop, for the evaluator and the live
// pipeline's workers alike.
Detection search(Detector& detector, const DetectorFrame& frame, const TargetTemplate& tmpl,
                 const SearchRequest& request);

// The backend a detector made with these parameters uses, "auto" (and
// "cpu") made concrete; "" for a detector without a network. `why` says why
// auto chose what it chose (the op XNNPACK refused, say). Builds the
// XNNPACK programs once to know: milliseconds.
std::string resolve_detector_backend(const DetectorParams& params, std::string* why = nullptr);

std::string to_string(DetectorKind kind);
// Parses "nanotrack-v2", "nanotrack-v3" or "ncc"; throws on anything else.
DetectorKind parse_detector_kind(const std::string& name);

} // namespace motiontrack
