// ORB keypoints and descriptors of a grey image: what
// cv::ORB::detectAndCompute gives, keypoint for keypoint and bit for bit.
//
// With one pyramid level (the default, orb_levels: 1) the keypoints come
// from our own FAST (fast_corners.h), are filtered and ranked as ORB does
// (OpenCV's KeyPointsFilter: the mask, the edge, the best n by score) and
// oriented by their intensity centroid. The descriptors: OpenCV's blur in
// ORB's layout, then ORB's random test pattern (patch sides other than 31)
// rotated and sampled by our own loop, 8 points at a time with AVX2. For a
// 31 px patch (a learnt pattern) OpenCV computes them; with more levels,
// OpenCV's ORB does it all.
//
// Why: OpenCV's ORB spends its time in FAST and the descriptors; ours does
// both with AVX2 (the microbenchmark OrbOnWorkImage compares them).
//
// Not thread-safe: one per CameraMotion.
#pragma once

#include <vector>

#include <opencv2/features2d.hpp>

#include "pipeline/motion/fast_corners.h"

namespace motiontrack {

struct OrbParams {
  int features = 100; // keypoints kept, the best by FAST score
  int levels = 1;     // pyramid levels, 1.2 apart
  int edge = 15;      // no keypoint nearer the image's edge
  int patch = 15;     // the orientation's and descriptor's patch side
  int fast_threshold = 20;
};

class OrbFeatures {
public:
  explicit OrbFeatures(const OrbParams& params);

  // `mask` empty or CV_8UC1 of grey's size: keypoints only where non-zero.
  void detect_and_compute(const cv::Mat& grey, const cv::Mat& mask,
                          std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors);

private:
  // The ORB orientation of a keypoint at integer pixel `at`, at least
  // patch / 2 from every edge: the angle in degrees of the intensity
  // centroid over the disc of radius patch / 2 (cv::fastAtan2's).
  float orientation(const cv::Mat& grey, cv::Point at) const;
  // ORB's descriptors of `keypoints` (octave 0, oriented), as
  // cv::ORB::compute gives them for a patch side other than 31.
  void describe(const cv::Mat& grey, const std::vector<cv::KeyPoint>& keypoints,
                cv::Mat& descriptors);

  OrbParams params_;
  cv::Ptr<cv::ORB> orb_;
  FastCorners fast_;
  std::vector<int> half_width_; // of the disc's row v, v = 0..patch / 2
  // The 256 pairs of points each descriptor compares, in patch coordinates
  // (ORB's random pattern for this patch side: its seed, its order).
  std::vector<float> pattern_x_, pattern_y_;
  cv::Mat bordered_; // the image with ORB's border, blurred inside
};

} // namespace motiontrack
