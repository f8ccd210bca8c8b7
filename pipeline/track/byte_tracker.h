// A detector-only multi-object tracker in the manner of ByteTrack (Zhang et
// al., 2022): a constant-velocity Kalman filter per track on its centre,
// aspect ratio and height, and each frame's detections associated by IoU in
// two rounds, the confident ones first, then the weak ones to the tracks
// still unmatched (a partly hidden target keeps its track on a weak
// detection instead of losing it). The standard peer of the MOT figures:
// no appearance, no Siamese search, nothing but boxes.
//
// Not thread-safe: one per stream.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "pipeline/common/geometry.h"

namespace motiontrack {

struct ScoredBox {
  Box box;
  float score = 0;
  int class_id = 0; // the detector's class (ByteTracker does not look at it)
};

struct ByteTrackParams {
  float high_score = 0.5f;      // matched in the first round, and may start a track
  float low_score = 0.1f;       // below high_score: only the second round; below this: ignored
  float start_score = 0.6f;     // a new track needs a detection of at least this
  double first_iou = 0.2;       // the least IoU of a first-round match
  double second_iou = 0.5;      // of a second-round match
  double unconfirmed_iou = 0.3; // of a new track's match on its second frame
  int max_lost_frames = 30;     // a lost track ends after this many frames unmatched
};

struct ByteTrackOutput {
  int id = 0;
  Box box;
  float score = 0; // its last detection's
};

class ByteTracker {
public:
  explicit ByteTracker(const ByteTrackParams& params = {});

  // One frame with detections: the tracks followed on it (confirmed, matched
  // on this frame), ids from 1, never reused.
  std::vector<ByteTrackOutput> update(const std::vector<ScoredBox>& detections);
  // One frame without (the detector not run): every confirmed track still
  // followed, at its prediction.
  std::vector<ByteTrackOutput> coast();

private:
  using State = Eigen::Matrix<double, 8, 1>; // cx, cy, w/h, h and their velocities
  using Covariance = Eigen::Matrix<double, 8, 8>;
  enum class TrackState { Tentative, Tracking, Lost };
  struct Track {
    int id = 0; // 0 until confirmed
    TrackState state = TrackState::Tentative;
    State mean;
    Covariance cov;
    float score = 0;
    int frames_unmatched = 0;
    Box box() const;
  };

  static Track start(const ScoredBox& d);
  static void predict(Track& t);
  static void correct(Track& t, const ScoredBox& d);
  // Pairs (track index, detection index) of the least total 1 − IoU among
  // those of IoU ≥ min_iou; the tracks and detections left are returned in
  // the two lists.
  std::vector<std::pair<size_t, size_t>> associate(std::vector<size_t>& tracks,
                                                   std::vector<size_t>& detections,
                                                   const std::vector<ScoredBox>& d,
                                                   double min_iou) const;
  std::vector<ByteTrackOutput> followed() const;

  ByteTrackParams params_;
  std::vector<Track> tracks_;
  int next_id_ = 1;
};

} // namespace motiontrack
