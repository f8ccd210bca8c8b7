// Tracking sequences on disk: frames plus ground truth, in either of two
// layouts. Single target (VOT/OTB/DAVIS as in ../shared/data/sequences):
// groundtruth.txt with one "x,y,w,h" line per frame. Many targets
// (MOTChallenge): gt.txt with "frame,id,x,y,w,h,conf,class,visibility"
// lines; every id becomes a target. Frames are the folder's (or its img/
// subfolder's) .jpg/.png files in name order.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/geometry.h"

namespace motiontrack::eval {

struct Sequence {
  std::string name;
  std::vector<std::string> frames; // file paths, in order
  cv::Size frame_size;
  bool multi_target = false;
  // Per target id: its box in each frame (nullopt where it is not annotated).
  std::map<int, std::vector<std::optional<Box>>> truth;

  cv::Mat load_frame(size_t index) const; // throws naming the file when unreadable
  // Decodes every frame once and keeps it, so that many runs over the same
  // sequence do not decode it again.
  void preload();

private:
  std::vector<cv::Mat> decoded_;
};

// Throws std::runtime_error naming the file (and line) for: no frames, a
// missing ground-truth file, a malformed line, a line count that does not
// match the frames, an empty box, a box wholly outside the image.
Sequence load_sequence(const std::string& dir);

// A synthetic sequence (see pipeline/synthetic_scene.h), frames rendered
// into `cache_dir`, so that the evaluator's main job needs no data.
Sequence synthetic_sequence(const std::string& cache_dir, int targets, int frames, unsigned seed);

} // namespace motiontrack::eval
