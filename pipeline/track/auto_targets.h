// Targets that start, are confirmed and end by themselves: an object
// detector's boxes, every few frames, against the targets a StreamTracker
// follows with the paper's method in between. A detection that no target
// covers starts one (where the zones allow it); a detection of the target's
// class that covers it confirms it; a target no detection of its class has
// confirmed for a while, in rounds where others of its class are seen,
// ends ("not seen"), as does one that has left the frame ("left the
// frame").
//
// Only the association is here: the caller runs the detector (and says
// which classes it keeps). Not thread-safe: one per stream, called by the
// thread that owns its StreamTracker.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "pipeline/track/byte_tracker.h"
#include "pipeline/track/stream_tracker.h"

namespace motiontrack {

// A closed polygon in frame pixels (at least three corners).
using Zone = std::vector<cv::Point2d>;

struct AutoTargetParams {
  float start_score = 0.6f;   // an uncovered detection of at least this starts a target
  double cover_iou = 0.3;     // a detection covers a target it overlaps at least this much
  double not_seen_s = 0.6;    // unconfirmed this long (while its class is seen): "not seen"
  double outside_share = 0.5; // "left the frame" once this share of its box is outside
  double min_side = 8;        // detections smaller than this (px) start nothing
  int max_targets = 64;       // no more are started beyond this many
  // A confirming detection is also a measurement of the target it covers
  // (StreamTracker::correct_target): the tracker's box drifts less.
  bool correct = true;
  // Found again: a detection that would start a track is first shown to
  // the tracks this ended in the last reacquire_s seconds (of its class,
  // last seen within reacquire_reach of their height from it); the one
  // whose appearance model answers on it best, with at least the
  // tracker's theta_d and a box overlapping it by reacquire_iou, starts
  // again under its old id. 0: never (the default: on the crowd clips a
  // NanoTrack template answers on other people too; docs/configuration.md).
  double reacquire_s = 0;
  double reacquire_reach = 3;
  double reacquire_iou = 0.5;
  int max_remembered = 16; // ended tracks kept for finding again, the newest
  // Where a detection stands is the middle of its box's bottom edge (a
  // person's feet, a car's road contact), so that a zone drawn on the
  // ground means what it shows. Empty start_zones: anywhere in the frame.
  std::vector<Zone> start_zones;    // tracks start only inside one of these
  std::vector<Zone> no_start_zones; // and never inside one of these
};

// The frame a round is on: the tracker's time (its motion model's units)
// and the stream's clock in seconds (for not_seen_s).
struct AutoTargetFrame {
  cv::Mat bgr;
  double time = 0;
  double seconds = 0;
};

struct StartedTarget {
  int id = 0;
  Box box; // the detection's
  int class_id = 0;
  float score = 0;          // the detection's that started it
  bool found_again = false; // an ended track's id, found again by its appearance
};

struct AutoTargetRound {
  std::vector<StartedTarget> started;
  std::vector<std::pair<int, std::string>> ended; // id and reason
  std::vector<std::pair<int, float>> confirmed;   // id and the covering detection's score
  // Starts that may_start allowed but the tracker could not make (its
  // detector threw on the template): why, one each.
  std::vector<std::string> failed;
};

// Whether a zone holds the point (inside or on its edge).
bool zone_holds(const Zone& zone, const cv::Point2d& p);
// Whether a detection of `box` may start a track by the zones of `params`.
bool zones_allow(const AutoTargetParams& params, const Box& box);

class AutoTargets {
public:
  // A last word on each target about to start (the caller's budget of
  // targets): false and it does not start. Empty: every one may.
  using MayStart = std::function<bool(const ScoredBox&)>;

  explicit AutoTargets(const AutoTargetParams& params = {}) : params_(params) {}

  // One detection round on the frame the tracker processed last, with its
  // results on that frame: targets matched to detections of their class,
  // ended, and started.
  AutoTargetRound apply(StreamTracker& tracker, const AutoTargetFrame& frame,
                        const std::vector<TargetResult>& results,
                        const std::vector<ScoredBox>& detections, const MayStart& may_start = {});

  // Between rounds: the targets on this frame that have left it end.
  AutoTargetRound end_departed(StreamTracker& tracker, const AutoTargetFrame& frame,
                               const std::vector<TargetResult>& results);

  // The class of a target this started (-1 for one it did not).
  int class_of(int id) const;

private:
  struct Followed {
    int class_id = 0;
    double last_round_s = 0; // the clock of the last round it was in
    double unseen_s = 0;     // since a detection covered it, in rounds that saw its class
  };
  void confirm_or_end(StreamTracker& tracker, double seconds,
                      const std::vector<const TargetResult*>& live,
                      const std::vector<ScoredBox>& detections, std::vector<bool>& covered,
                      AutoTargetRound& round);
  void start_uncovered(StreamTracker& tracker, const AutoTargetFrame& frame,
                       const std::vector<const TargetResult*>& live,
                       const std::vector<ScoredBox>& detections, const std::vector<bool>& covered,
                       const MayStart& may_start, AutoTargetRound& round);
  void forget_gone(const StreamTracker& tracker);
  // Ends a target this follows, keeping its appearance to find it again.
  void end(StreamTracker& tracker, int id, const Box& last_box, double seconds,
           const std::string& reason, AutoTargetRound& round);
  // The ended track a detection shows, by appearance; 0 when none.
  int found_again(StreamTracker& tracker, const ScoredBox& d, double seconds);

  // An ended track that may still be found again.
  struct Remembered {
    int id = 0;
    int class_id = 0;
    double ended_s = 0;
    Box last_box;
    std::unique_ptr<TargetTemplate> tmpl;
  };

  AutoTargetParams params_;
  std::map<int, Followed> followed_;   // the targets this started, by id
  std::vector<Remembered> remembered_; // oldest first
};

} // namespace motiontrack
