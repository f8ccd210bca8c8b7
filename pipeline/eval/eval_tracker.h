// What the evaluator drives: a set of targets on one stream, stepped frame
// by frame. Adapters for MotionTrack's StreamTracker and for OpenCV's CSRT
// and KCF, so peers run under exactly the same protocol.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/common/geometry.h"
#include "pipeline/detect/detector.h"
#include "pipeline/track/stream_tracker.h"

namespace motiontrack::eval {

struct StepOutput {
  Box box;
  // The centre predicted before detection; nullopt for trackers that have
  // no motion model (their prediction is the last output).
  std::optional<cv::Point2d> predicted;
  double confidence = 1.0; // the detector's score (1 for peers that report none)
  // The tracker says the target is in view (tracking), not coasting on its
  // prediction; peers that cannot tell say true.
  bool in_view = true;
};

class EvalTracker {
public:
  virtual ~EvalTracker() = default;
  // Adds a target on `frame` (the frame last stepped, or the first).
  virtual int add(const cv::Mat& frame, const Box& box, double time) = 0;
  virtual void remove(int id) = 0;
  // Every target still tracked; one the tracker gave up on (lost, then
  // removed) is missing, and the protocol counts that as a failure.
  virtual std::map<int, StepOutput> step(const cv::Mat& frame, double time) = 0;
  // Before the first step: the boxes of the targets that will be added on
  // the first frame, as a live stream's config names them up front.
  virtual void set_initial_targets(const std::vector<Box>&) {}
};

// MotionTrack with the given variant parameters; the detector is shared by
// all targets of the stream (one thread drives it).
std::unique_ptr<EvalTracker> make_motiontrack(const TrackerParams& params,
                                              std::shared_ptr<Detector> detector);
// "csrt" or "kcf"; throws std::invalid_argument on anything else.
std::unique_ptr<EvalTracker> make_opencv_tracker(const std::string& kind);

} // namespace motiontrack::eval
