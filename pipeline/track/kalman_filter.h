// Constant-velocity Kalman filter on s = (cx, cy, w, h, vx, vy), the paper's
// motion model. The state lives in reference-frame coordinates (the caller
// maps measurements in and predictions out through the homography). Pure
// math: no threads, no I/O; one instance per target, owned by its tracker.
#pragma once

#include <Eigen/Core>

#include "pipeline/common/geometry.h"

namespace motiontrack {

using State = Eigen::Matrix<double, 6, 1>;
using StateCov = Eigen::Matrix<double, 6, 6>;
using Measurement = Eigen::Matrix<double, 4, 1>;

// Noise levels. Position and velocity noise are relative to the target's
// scale sqrt(w*h) and size noise to the side it belongs to, so one setting
// serves a 20 px pedestrian and a 200 px car alike. Time is counted in
// nominal frame intervals (dt = 1 for consecutive frames, 3 at stride 3, or
// the true gap when a live source drops frames).
struct KalmanParams {
  double q_accel =
      0.10; // process: white acceleration, std per frame² (× scale); fitted (BENCHMARKS.md)
  double q_size = 0.02;   // process: random walk of w and h, std per frame (× side)
  double r_pos = 0.02;    // measurement: centre std (× scale)
  double r_size = 0.01;   // measurement: size std (× side)
  double init_vel = 0.10; // initial velocity std per frame (× scale); velocity starts at 0
  // Velocity kept per frame interval (1 = the paper's constant velocity). A
  // value under 1 makes velocity decay between measurements (v ← ρ^dt v,
  // x += v·(1 + ρ + … + ρ^(dt−1))), which predicts better when velocity is
  // estimated from noisy detections of erratic targets. 1 by
  // cross-validation over clips (BENCHMARKS.md): the 0.75 that wins in
  // sample wins on a few clips and loses on the held-out ones.
  double velocity_damping = 1.0;
};

class KalmanFilter {
public:
  KalmanFilter() = default;
  KalmanFilter(const KalmanParams& params, const Box& box);

  // s = F s, V = F V Fᵀ + Q, over dt frame intervals.
  void predict(double dt);
  // Standard update with z = (cx, cy, w, h); velocity is not observed.
  void update(const Box& measured);
  Box box() const { return Box::from_centre(s_(0), s_(1), s_(2), s_(3)); }
  cv::Point2d velocity() const { return {s_(4), s_(5)}; }
  const State& state() const { return s_; }
  const StateCov& covariance() const { return V_; }
  // Replaces the state wholesale (the reference hand-over maps it into a new frame).
  void reset(const State& s, const StateCov& V) { s_ = s, V_ = V; }

private:
  double scale() const;

  KalmanParams params_;
  State s_ = State::Zero();
  StateCov V_ = StateCov::Identity();
};

} // namespace motiontrack
