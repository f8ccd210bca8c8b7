// One sequence through either path of the one tracking loop, with the
// targets annotated on its first frame and no re-initialisation (a
// server's view: targets start once and are tracked to the end or until
// lost). replay_live() runs it through the real LivePipeline (folder
// source, backpressure, the given number of detection workers, every
// stage on its own thread); replay_offline() through StreamTracker::process
// on the calling thread, as the evaluator does. The two must agree box for
// box (tests/test_replay.cpp), which is what makes the evaluator's figures
// the server's.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "pipeline/detect/detector.h"
#include "pipeline/eval/sequence.h"
#include "pipeline/live/live_types.h"
#include "pipeline/track/stream_tracker.h"

namespace motiontrack::eval {

struct Replay {
  // Per processed frame: the output box of every target still tracked, by
  // ground-truth id.
  std::vector<std::map<int, Box>> boxes;
  double seconds = 0; // wall time of the run
};

// Throws when the sequence has no target on its first frame.
Replay replay_live(const Sequence& seq, const TrackerParams& tracker,
                   const DetectorParams& detector, int workers);
Replay replay_offline(const Sequence& seq, const TrackerParams& tracker,
                      std::shared_ptr<Detector> detector);

// A sequence through the real LivePipeline with no given targets: the
// stream's automatic targets (`auto_targets`, enabled) start and end them,
// with the pipeline's object detector. Every published track on every
// frame as MOTChallenge records (frame 1-based), a track's first frame
// included; "the server's path" of the MOT figures.
std::vector<MotRecord> replay_live_mot(const Sequence& seq, const TrackerParams& tracker,
                                       const DetectorParams& detector, int workers,
                                       const AutoTargetConfig& auto_targets,
                                       const ObjectDetectorParams& objects = {});

// The one-pass (no re-initialisation) scores of a replay: mean IoU over
// every annotated target-frame (a target no longer tracked scores 0), and
// the frames where a tracked target's IoU is 0.
struct ReplayScore {
  long target_frames = 0;
  double mean_iou = 0;
  long zero_overlap = 0;
};
ReplayScore score_replay(const Sequence& seq, const Replay& r);

// The largest difference between two replays' box coordinates (px), and
// the number of target-frames present in one and not the other.
struct ReplayDiff {
  double max_px = 0;
  long mismatched = 0;
};
ReplayDiff compare_replays(const Replay& a, const Replay& b);

} // namespace motiontrack::eval
