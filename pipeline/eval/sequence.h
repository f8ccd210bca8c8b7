// Tracking sequences on disk: frames plus ground truth, in either of two
// layouts. Single target (VOT/OTB/DAVIS as in ../shared/data/sequences,
// UAV123/DTB70/UAVDT as scripts/build-more-sequences.py writes them):
// groundtruth.txt with one "x,y,w,h" line per frame, "NaN,NaN,NaN,NaN"
// where the target is out of view (not scored, and no failure). Many targets
// (MOTChallenge): gt.txt with "frame,id,x,y,w,h,conf,class,visibility"
// lines; every id becomes a target. Frames are the folder's (or its img/
// subfolder's) .jpg/.png files in name order.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/common/geometry.h"

namespace motiontrack::eval {

struct Sequence {
  std::string name;
  std::vector<std::string> frames; // file paths, in order
  cv::Size frame_size;
  bool multi_target = false;
  // Per target id: its box in each frame (nullopt where it is not annotated).
  std::map<int, std::vector<std::optional<Box>>> truth;

  cv::Mat load_frame(size_t index) const; // throws naming the file when unreadable
  // Decodes every stride-th frame once and keeps it, so that many runs over
  // the same sequence do not decode it again (the others are read when asked).
  void preload(int stride = 1);

private:
  std::vector<cv::Mat> decoded_;
};

// Throws std::runtime_error naming the file (and line) for: no frames, a
// missing ground-truth file, a malformed line, a line count that does not
// match the frames, an empty box, a box wholly outside the image.
Sequence load_sequence(const std::string& dir);

// One line of a MOTChallenge file.
struct MotRecord {
  int frame = 0; // 1-based
  int id = 0;
  Box box;
  double confidence = 1; // 1 when the line has no 7th column
  int line = 0;          // its line in the file
};

// Every line of a MOTChallenge file ("frame,id,x,y,w,h[,conf,...]"), in
// file order. Throws std::runtime_error naming file:line for a malformed
// value, fewer than six columns, a frame below 1 or an id below 0.
std::vector<MotRecord> read_mot_file(const std::string& path);

// "frame,id,x,y,w,h,conf,-1,-1,-1": a line of tracker output as MOTChallenge
// evaluators (TrackEval, py-motmetrics) read it. frame is 1-based.
std::string mot_line(int frame, int id, const Box& b, double confidence);

// A synthetic sequence (see pipeline/scene/synthetic_scene.h), frames rendered
// into `cache_dir`, so that the evaluator's main job needs no data.
Sequence synthetic_sequence(const std::string& cache_dir, int targets, int frames, unsigned seed);

} // namespace motiontrack::eval
