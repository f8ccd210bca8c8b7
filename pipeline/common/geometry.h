// Plain geometry shared by every part of the tracker: boxes, overlap and
// mapping of points and boxes through a homography. Pure functions, no state.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace motiontrack {

// An axis-aligned box: top-left corner plus size, in pixels (double so that
// sub-pixel motion survives the Kalman filter and homography round trips).
struct Box {
  double x = 0, y = 0, w = 0, h = 0;

  double cx() const { return x + w / 2; }
  double cy() const { return y + h / 2; }
  cv::Point2d centre() const { return {cx(), cy()}; }
  double area() const { return w > 0 && h > 0 ? w * h : 0.0; }
  bool valid() const { return w > 0 && h > 0; }

  static Box from_centre(double cx, double cy, double w, double h) {
    return {cx - w / 2, cy - h / 2, w, h};
  }
  cv::Rect2d rect() const { return {x, y, w, h}; }
};

// Intersection over union; 0 when either box is empty.
double iou(const Box& a, const Box& b);

// Fraction of a's area that lies inside b (0 when a is empty).
double fraction_covered(const Box& a, const Box& b);

// The largest fraction of `a` covered by any one of `others`.
double max_fraction_covered(const Box& a, const std::vector<Box>& others);

// Fraction of the box's area that lies inside a w x h image.
double fraction_inside(const Box& b, int image_w, int image_h);

// The one rule for a box a user hands in (config, command, HTTP): the part
// of it inside the w x h frame, so that a box that sticks out of the frame
// (a ground truth 0.4 px past the edge) is clipped, as the evaluator scores
// it; nullopt for a box that is not finite, empty, or wholly outside.
std::optional<Box> clipped_to_frame(const Box& b, int image_w, int image_h);
// Why clipped_to_frame refuses b ("" where it does not), e.g. "box
// 700,10,20,20 is not inside the 640x480 frame".
std::string frame_refusal(const Box& b, int image_w, int image_h);

// Maps a point through a 3x3 homography (CV_64F).
cv::Point2d map_point(const cv::Matx33d& H, cv::Point2d p);

// How far apart two homographies send an image's points: the largest (or,
// with `mean`, the mean) distance between A's and B's images of a grid over
// a `size` image, every 40 px from 20 px in. The measure of a homography
// estimate against a known one (tests, motiontrack-microbench).
double grid_displacement(const cv::Matx33d& A, const cv::Matx33d& B, cv::Size size,
                         bool mean = false);

// The four corners of a box, clockwise from the top-left.
std::array<cv::Point2d, 4> corners(const Box& b);

// Maps a box through H: its centre is mapped exactly, and its size is
// recomputed from the mapped corners (the mean extent of opposite edges), so
// a rotation or perspective tilt of H does not inflate the box the way an
// axis-aligned bounding box of the corners would.
Box map_box(const cv::Matx33d& H, const Box& b);

// The 2x2 Jacobian of H at p: how a small displacement (a velocity) at p is
// carried into the target frame.
cv::Matx22d jacobian_at(const cv::Matx33d& H, cv::Point2d p);

} // namespace motiontrack
