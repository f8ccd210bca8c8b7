// Ratio-test matches between two sets of binary descriptors (ORB's: rows of
// 32 bytes, compared by Hamming distance): for each query row, its nearest
// and second-nearest train rows, and the pair kept when the nearest is
// clearly nearer (Lowe's test). The same pairs as cv::BFMatcher::knnMatch
// with k = 2 and the same test (ties go to the lower train index, as in
// OpenCV's batchDistance), in a fraction of its time: OpenCV computes each
// of the 100 x 100 distances through a general per-pair call, here a
// hardware popcount loop.
#pragma once

#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace motiontrack {

// (query row, train row) for every query row whose nearest train row's
// distance d1 and second d2 pass d1 < ratio * d2; in query order. Nothing
// when train has fewer than 2 rows. Both CV_8U with the same number of
// columns (any multiple of 8 bytes; ORB's 32).
std::vector<std::pair<int, int>> ratio_matches(const cv::Mat& query, const cv::Mat& train,
                                               double ratio);

} // namespace motiontrack
