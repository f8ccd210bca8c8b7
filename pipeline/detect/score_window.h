// The cosine (Hann) prior that Siamese trackers put on their score map, in a
// form that can be moved and widened: the adaptive search region expresses
// itself through it. Pure function.
#pragma once

#include <opencv2/core.hpp>

namespace motiontrack {

// An n x n CV_32F window. Cell i has weight 0.5 + 0.5·cos(π t) with
// t = (i − c) / ((n − 1)/2 · scale) (0 where |t| ≥ 1), c the centre in cell
// units. With c = (n − 1)/2 and scale = 1 it equals numpy's
// outer(hanning(n), hanning(n)), NanoTrack's own window.
cv::Mat hann_window(int n, cv::Point2d centre_cells, double scale);

} // namespace motiontrack
