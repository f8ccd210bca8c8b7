// The mean colour of a BGR frame, as cv::mean gives it (the same sums, the
// same division) at a fraction of its cost: the tracker takes it on every
// frame to fill the parts of a crop outside the image, and on a large frame
// cv::mean costs a sizeable share of decoding it.
#pragma once

#include <opencv2/core.hpp>

namespace motiontrack {

// The fast way for CV_8UC3 (channel 3 of the result 0, as cv::mean's);
// cv::mean itself for any other type.
cv::Scalar bgr_mean(const cv::Mat& bgr);

} // namespace motiontrack
