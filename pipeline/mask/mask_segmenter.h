// A per-target mask when the detector has none of its own, inside the
// target's box, on a downscaled patch of the box and a context ring around
// it (inside: probably the target; the ring: background). Two methods:
// - colour (the default): a colour-histogram classifier,
//   target (the box, weighted to its centre) against background (the ring),
//   with a position prior, its probabilities smoothed by a guided filter
//   (edge-aware, so the cut follows the image's edges as a graph cut would)
//   and thresholded; re-estimated once from its own mask. About a
//   millisecond per target.
// - grabcut: OpenCV's GrabCut from the box. Tens of milliseconds per target.
// Pure functions: no state, any thread, the same mask whichever worker
// computes it.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "pipeline/common/geometry.h"

namespace motiontrack {

enum class MaskMethod { Colour, GrabCut };

// "colour" | "grabcut"; throws std::invalid_argument naming the value.
MaskMethod parse_mask_method(const std::string& name);
const char* mask_method_name(MaskMethod m);

struct MaskParams {
  MaskMethod method = MaskMethod::Colour;
  double context = 0.5; // background ring around the box, as a fraction of its side
  // A segmentation covering less of the box than this has most likely cut
  // the target apart (low contrast): the box is used.
  double min_fill = 0.35;
  // grabcut
  int iterations = 3; // GrabCut iterations
  int max_side = 160; // the box is downscaled to at most this many pixels a side
  // colour
  int colour_side = 64;  // the box is downscaled to at most this a side
  int colour_bits = 4;   // bits per channel of the BGR histograms (4: 4096 bins)
  int colour_passes = 2; // the second re-estimates the target's colours from the mask
  int guided_radius = 4; // guided filter radius, patch pixels
  // The guided filter's regularisation, (grey levels)^2, and the position
  // prior (0.5 ± spread/2, centre to box corner): both by leaving one DAVIS
  // clip out (motiontrack-mask-eval --cross-validate), the values most
  // folds chose.
  double guided_eps = 30;
  double prior_spread = 0.4;
};

// CV_8U, the size of the box rounded to whole pixels (x, y, w, h rounded),
// 255 on the target; empty when the box is empty or outside the frame.
cv::Mat segment_in_box(const cv::Mat& bgr, const Box& box, const MaskParams& params = {});

// The box rounded as segment_in_box rounds it.
cv::Rect mask_rect(const Box& box);

} // namespace motiontrack
