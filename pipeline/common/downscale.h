// A fast low-pass downscale: exact 2x2 means (OpenCV's quick INTER_AREA
// case: even sides, factor 2) while the image is at least twice the
// target's width, then bilinear for the remaining factor (< 2, where
// bilinear barely aliases). OpenCV's one-step INTER_AREA at a non-integer
// factor is its slow general path, many times the cost of this one
// (BENCHMARKS.md has the figures).
// Pixel centres compose, so the result maps src pixels by `scale` as one
// resize would. Any number of channels, 8-bit or float.
#pragma once

#include <opencv2/core.hpp>

namespace motiontrack {

// dst = src scaled by `scale` (<= 1; 1 or more: a shallow copy of src).
void downscale(const cv::Mat& src, cv::Mat& dst, double scale);

} // namespace motiontrack
