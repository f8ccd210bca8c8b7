// A per-target mask when the detector has none of its own: GrabCut inside
// the target's box, started from the box itself (inside: probably the
// target; the context ring around it: background), on a downscaled patch so
// that it costs a few milliseconds per target. Pure function: no state, any
// thread.
#pragma once

#include <opencv2/core.hpp>

#include "pipeline/geometry.h"

namespace motiontrack {

struct MaskParams {
  int iterations = 3;   // GrabCut iterations
  double context = 0.5; // background ring around the box, as a fraction of its side
  int max_side = 160;   // the box is downscaled to at most this many pixels a side
  // A segmentation covering less of the box than this has most likely cut
  // the target apart (GrabCut's failure on low contrast): the box is used.
  double min_fill = 0.35;
};

// CV_8U, the size of the box rounded to whole pixels (x, y, w, h rounded),
// 255 on the target; empty when the box is empty or outside the frame.
cv::Mat segment_in_box(const cv::Mat& bgr, const Box& box, const MaskParams& params = {});

// The box rounded as segment_in_box rounds it.
cv::Rect mask_rect(const Box& box);

} // namespace motiontrack
