// A BGR frame's grey image at half size, in one pass: bit for bit what
// cv::cvtColor(BGR2GRAY) and then a 2x2 INTER_AREA halving give (each
// pixel's grey rounded as OpenCV rounds it, then the 2x2 mean rounded), as
// `downscale` does its first halving. An odd last row or column is dropped.
//
// Why: the camera motion's grey conversion is the one part that grows with
// the frame, and it is bound by memory: it reads the frame, writes a grey
// image a third its size, and the halving reads that again. One pass reads
// the frame and writes a quarter.
#pragma once

#include <opencv2/core.hpp>

namespace motiontrack {

// `bgr` CV_8UC3 (a view is fine), at least 2x2. `half`: CV_8UC1 of
// (cols / 2) x (rows / 2), reallocated only when its size changes.
void grey_halved(const cv::Mat& bgr, cv::Mat& half);

// The same by cv::cvtColor and cv::resize: the reference for tests and for
// machines without AVX2.
void grey_halved_by_opencv(const cv::Mat& bgr, cv::Mat& half);

} // namespace motiontrack
