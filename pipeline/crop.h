// Square crops around a point, resampled to a fixed size, padded with a fill
// colour where they leave the image. Shared by the detectors.
#pragma once

#include <opencv2/core.hpp>

namespace motiontrack {

// The square of side `side` frame pixels centred on `centre`, resampled to
// out_size x out_size (bilinear). Equivalent to NanoTrack's get_subwindow
// (mean-padded crop, then resize) but in one warp, at sub-pixel precision.
// Its buffer may be one this thread cropped into before and everyone let go
// of (pipeline/buffer_pool.h).
cv::Mat crop_square(const cv::Mat& image, cv::Point2d centre, double side, int out_size,
                    const cv::Scalar& fill);

} // namespace motiontrack
