// FAST-9 corners of a grey image with non-maximum suppression: the same
// keypoints, in the same order and with the same responses, as
// cv::FAST(image, keypoints, threshold, true).
//
// A pixel is a corner when 9 contiguous pixels of the 16 on the circle of
// radius 3 round it are all brighter than it by more than `threshold`, or
// all darker. Its score is the largest difference for which that still
// holds, less one; a corner is kept when its score beats all 8 neighbours'
// (a pixel that is no corner scores 0).
//
// Why our own: ORB's detection is nearly all OpenCV's FAST, which tests and
// then scores pixel by pixel. Here all of a row's scores come 32 pixels at a
// time (AVX2, checked at run time; cv::FAST without it).
//
// Not thread-safe (the score buffer): one per CameraMotion.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace motiontrack {

class FastCorners {
public:
  // `grey` CV_8UC1 (a view is fine: only its own pixels are read);
  // `threshold` 0-255, others clamped (cv::FAST's vector path wraps one
  // above 255 to a byte instead). Keypoints: size 7, angle -1, response the
  // score.
  void detect(const cv::Mat& grey, int threshold, std::vector<cv::KeyPoint>& keypoints);

private:
  std::vector<unsigned char> scores_; // one per pixel, 0 where no corner
};

} // namespace motiontrack
