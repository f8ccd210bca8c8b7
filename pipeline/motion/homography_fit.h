// The least-squares homography of point pairs that are all inliers: the H
// minimising the sum of squared reprojection errors |dst - H(src)|^2, the
// same objective as cv::findHomography(src, dst, 0) (a normalised DLT, then
// Levenberg-Marquardt). Camera motion refits its accepted fits with it on
// the sub-pixel flow inliers: OpenCV's form of the same fit spends most of
// its time in general Mat arithmetic for an 8x8 problem; this one works on
// fixed-size Eigen matrices.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace motiontrack {

// H (h33 = 1) from at least 4 pairs; false, H untouched, when there are
// fewer, the sizes differ, or the points are degenerate (collinear or
// coincident: no unique H).
bool fit_homography_least_squares(const std::vector<cv::Point2f>& src,
                                  const std::vector<cv::Point2f>& dst, cv::Matx33d& H);

} // namespace motiontrack
