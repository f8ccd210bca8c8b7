// The camera-motion half of a stream's frame, as both the offline loop
// (StreamTracker::process) and the live pipeline's optical-flow and
// homography stages run it, so that the two cannot drift apart:
// - the slice schedule: a new reference frame every n processed frames
//   (n = reference_interval), the first frame being the first reference;
// - which target boxes are kept out of the background. Frame k excludes the
//   targets as they stood after frame k−2 was finished (its updates, lost
//   tracks removed, targets added on it), and the stream's initial targets
//   while k < 2. Two frames back, not one, because a stage pipeline computes
//   the flow of frame k while frame k−1 is still being detected; the
//   offline loop follows the same rule, so it gives the server's boxes.
//
// Threading: correspond() and fit() are called by one thread at a time, in
// frame order, fit(k) before correspond(k+1) (LK starts from the last H).
// record(k) must happen-before exclusion(k+2); the caller orders the two
// (the live pipeline's update stage publishes its progress with release).
// record(j) and exclusion(k) for j ≠ k−2 may run concurrently: they touch
// different slots.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "pipeline/motion/camera_motion.h"

namespace motiontrack {

class StreamMotion {
public:
  // decouple false: every frame gets the identity, no reference is kept.
  StreamMotion(const CameraMotionParams& params, bool decouple, int reference_interval);

  // The stream's first targets (a config's, or the evaluator's first
  // annotations): excluded from frames 0 and 1.
  void set_initial_targets(std::vector<Box> boxes) { initial_ = std::move(boxes); }
  const std::vector<Box>& initial_targets() const { return initial_; }

  // The boxes to keep out of frame k's background.
  const std::vector<Box>& exclusion(int64_t k) const;
  // The targets' boxes once frame k is finished (the input of exclusion(k+2)).
  void record(int64_t k, std::vector<Box> boxes);

  // The optical-flow half (the costly part) and the homography half. fit()
  // also decides the hand-over: MotionEstimate::reference_after is set on
  // the frame that becomes the next slice's reference.
  Correspondences correspond(const cv::Mat& bgr, const std::vector<Box>& exclude);
  MotionEstimate fit(const Correspondences& c, const std::vector<Box>& exclude);

  bool decouple() const { return decouple_; }

private:
  CameraMotion motion_;
  bool decouple_;
  int interval_;
  int frames_in_slice_ = 0;
  std::vector<Box> initial_;
  std::array<std::vector<Box>, 4> after_; // record(j) writes [j % 4]
};

} // namespace motiontrack
