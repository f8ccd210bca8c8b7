// Square crops around a point, resampled to a fixed size, padded with a fill
// colour where they leave the image. Shared by the detectors.
#pragma once

#include <opencv2/core.hpp>

namespace motiontrack {

// The square of side `side` frame pixels centred on `centre`, resampled to
// out_size x out_size (bilinear). Equivalent to NanoTrack's get_subwindow
// (mean-padded crop, then resize) but in one warp, at sub-pixel precision.
// Its buffer may be one this thread cropped into before and everyone let go
// of (pipeline/common/buffer_pool.h).
cv::Mat crop_square(const cv::Mat& image, cv::Point2d centre, double side, int out_size,
                    const cv::Scalar& fill);

// The same square with the same values, written as floats into `out`
// (out_size x out_size, CV_32F with the image's channels; made so when it is
// not): warpAffine's bilinear fixed point reproduced exactly, but computed
// by rows and columns. For a network's input, which is float: cropping into
// the input buffer itself skips the conversion pass, and because the square
// is axis-aligned every output row reads the same two source rows and every
// column the same two columns, with no per-pixel table: about half the
// warp's time (BENCHMARKS.md, "XNNPACK detector"). Exact, not merely close: a float
// crop with other roundings moved the tracking figures of the 20 clips by
// more than their noise, and let the server's and the evaluator's paths
// part (their centres differ in the last bits). 8-bit images of 1 to 4
// channels.
void crop_square_float(const cv::Mat& image, cv::Point2d centre, double side, int out_size,
                       const cv::Scalar& fill, cv::Mat& out);

} // namespace motiontrack
