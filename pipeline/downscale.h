// A fast low-pass downscale: exact 2x2 means (OpenCV's quick INTER_AREA
// case: even sides, factor 2) while the image is at least twice the
// target's width, then bilinear for the remaining factor (< 2, where
// bilinear barely aliases). OpenCV's one-step INTER_AREA at a non-integer
// factor is its slow general path: 0.6 ms for a grey 854x480 frame to 256 px
// and 1.7 ms at 1210x681 on this machine, against about 0.05 ms here.
// Pixel centres compose, so the result maps src pixels by `scale` as one
// resize would. Any number of channels, 8-bit or float.
#pragma once

#include <opencv2/core.hpp>

namespace motiontrack {

// dst = src scaled by `scale` (<= 1; 1 or more: a shallow copy of src).
void downscale(const cv::Mat& src, cv::Mat& dst, double scale);

} // namespace motiontrack
