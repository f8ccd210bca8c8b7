// Targets that start, are confirmed and end by themselves: an object
// detector's boxes, every few frames, against the targets a StreamTracker
// follows with the paper's method in between. A detection that no target
// covers starts one; a detection that covers a target confirms it; a target
// no detection has confirmed for a few rounds ends ("not seen"), as does one
// that has left the frame ("left the frame").
//
// Only the association is here: the caller runs the detector (and says
// which class it keeps). Not thread-safe: one per stream, called by the
// thread that owns its StreamTracker.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "pipeline/track/byte_tracker.h"
#include "pipeline/track/stream_tracker.h"

namespace motiontrack {

struct AutoTargetParams {
  float start_score = 0.6f;   // an uncovered detection of at least this starts a target
  double cover_iou = 0.3;     // a detection covers a target it overlaps at least this much
  int unconfirmed_rounds = 3; // rounds without a covering detection before "not seen"
  double outside_share = 0.5; // "left the frame" once this share of its box is outside
  double min_side = 8;        // detections smaller than this (px) start nothing
  int max_targets = 64;       // no more are started beyond this many
};

struct AutoTargetRound {
  std::vector<int> started;
  std::vector<std::pair<int, std::string>> ended; // id and reason
};

class AutoTargets {
public:
  explicit AutoTargets(const AutoTargetParams& params = {}) : params_(params) {}

  // One detection round on the frame the tracker processed last (`bgr`,
  // at `time`), with its results on that frame: targets matched to
  // detections, ended, and started.
  AutoTargetRound apply(StreamTracker& tracker, const cv::Mat& bgr, double time,
                        const std::vector<TargetResult>& results,
                        const std::vector<ScoredBox>& detections);

  // Between rounds: the targets on this frame that have left it end.
  AutoTargetRound end_departed(StreamTracker& tracker, const cv::Size& frame,
                               const std::vector<TargetResult>& results);

private:
  AutoTargetParams params_;
  std::map<int, int> unconfirmed_; // target id → rounds since a detection covered it
};

} // namespace motiontrack
