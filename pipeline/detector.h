// The detector interface: what the tracker asks of a Siamese (or any
// template) detector. One search in, one box and a confidence out.
//
// Threading: a Detector owns its network and scratch buffers and is NOT
// thread-safe; give each worker thread its own instance (create() again).
// Templates are plain data: one made by any instance can be used by all
// instances of the same kind, from any thread, at the same time.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/geometry.h"

namespace motiontrack {

// A frame as the detector sees it: the BGR image and the colour used to pad
// crops that leave the image (NanoTrack pads with the per-channel mean).
struct DetectorFrame {
  cv::Mat bgr;
  cv::Scalar fill;
  static DetectorFrame from(const cv::Mat& bgr) { return {bgr, cv::mean(bgr)}; }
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
};

struct Detection {
  Box box;               // the detector's output, size already smoothed by it
  Box raw;               // the best candidate before any size smoothing
  double confidence = 0; // the raw classification score of the chosen candidate
  cv::Mat mask;          // optional: CV_8U within `box`; empty when the detector has none
};

// Per-target appearance model, opaque to the tracker.
struct TargetTemplate {
  virtual ~TargetTemplate() = default;
};

enum class DetectorKind { NanoTrackV2, NanoTrackV3, Ncc };

struct DetectorParams {
  DetectorKind kind = DetectorKind::NanoTrackV2;
  std::string model_dir;       // backbone.onnx and (upstream-)head.onnx (NanoTrack only)
  std::string backend = "cpu"; // cpu | opencl | cuda (OpenCV DNN backend/target)
  // NanoTrack post-processing; negative = the model's upstream value.
  double window_influence = -1, penalty_k = -1, lr = -1;
};

class Detector {
public:
  virtual ~Detector() = default;
  virtual std::string name() const = 0;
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

std::string to_string(DetectorKind kind);
// Parses "nanotrack-v2", "nanotrack-v3" or "ncc"; throws on anything else.
DetectorKind parse_detector_kind(const std::string& name);

} // namespace motiontrack
