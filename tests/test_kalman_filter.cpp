#include "pipeline/track/kalman_filter.h"

#include <random>

#include <gtest/gtest.h>

namespace motiontrack {
namespace {

// The paper's model: no velocity damping.
KalmanParams constant_velocity() {
  KalmanParams p;
  p.velocity_damping = 1.0;
  return p;
}

TEST(KalmanFilter, ConvergesOnConstantVelocityTrack) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.5);
  const cv::Point2d v(4.0, -2.5);
  KalmanParams p = constant_velocity(); // noise levels that match this track
  p.q_accel = 0.002;                    // smooth motion, 1.5 px jitter
  p.r_pos = 0.03;
  KalmanFilter kf(p, Box::from_centre(100, 200, 40, 60));
  EXPECT_EQ(kf.velocity(), cv::Point2d(0, 0)); // velocity starts at 0
  for (int t = 1; t <= 60; ++t) {
    kf.predict(1.0);
    kf.update(Box::from_centre(100 + v.x * t + noise(rng), 200 + v.y * t + noise(rng), 40, 60));
  }
  EXPECT_NEAR(kf.velocity().x, v.x, 0.3);
  EXPECT_NEAR(kf.velocity().y, v.y, 0.3);
  kf.predict(1.0);
  EXPECT_NEAR(kf.box().cx(), 100 + v.x * 61, 2.0);
  EXPECT_NEAR(kf.box().cy(), 200 + v.y * 61, 2.0);
  EXPECT_NEAR(kf.box().w, 40, 1.0);
}

TEST(KalmanFilter, PredictionScalesWithTimeGap) {
  KalmanFilter kf(constant_velocity(), Box::from_centre(0, 0, 50, 50));
  for (int t = 1; t <= 30; ++t) {
    kf.predict(1.0);
    kf.update(Box::from_centre(3.0 * t, 0, 50, 50));
  }
  const double x0 = kf.box().cx();
  const double var0 = kf.covariance()(0, 0);
  kf.predict(3.0); // three frame intervals, e.g. two frames dropped
  EXPECT_NEAR(kf.box().cx() - x0, 3.0 * kf.velocity().x, 1e-9);
  EXPECT_NEAR(kf.velocity().x, 3.0, 0.2);
  EXPECT_GT(kf.covariance()(0, 0), var0); // V = F V Fᵀ + Q grows with dt
}

TEST(KalmanFilter, CoastingGrowsUncertaintyWithoutMovingOffTrack) {
  KalmanFilter kf(constant_velocity(), Box::from_centre(10, 10, 30, 30));
  for (int t = 1; t <= 20; ++t) {
    kf.predict(1.0);
    kf.update(Box::from_centre(10 + 2.0 * t, 10, 30, 30));
  }
  double last = kf.covariance()(0, 0);
  for (int t = 21; t <= 25; ++t) { // occlusion: predict only
    kf.predict(1.0);
    EXPECT_GT(kf.covariance()(0, 0), last);
    last = kf.covariance()(0, 0);
  }
  EXPECT_NEAR(kf.box().cx(), 10 + 2.0 * 25, 2.0);
}

TEST(KalmanFilter, DampedVelocityDecaysBetweenMeasurements) {
  KalmanParams p = constant_velocity();
  KalmanFilter cv_kf(p, Box::from_centre(0, 0, 40, 40));
  p.velocity_damping = 0.5;
  KalmanFilter damped(p, Box::from_centre(0, 0, 40, 40));
  for (int t = 1; t <= 30; ++t) {
    for (KalmanFilter* k : {&cv_kf, &damped}) {
      k->predict(1.0);
      k->update(Box::from_centre(4.0 * t, 0, 40, 40));
    }
  }
  const double v = damped.velocity().x, x = damped.box().cx();
  damped.predict(2.0);
  EXPECT_NEAR(damped.velocity().x, v * 0.25, 1e-9);        // v ← ρ^dt v
  EXPECT_NEAR(damped.box().cx() - x, v * (1 + 0.5), 1e-9); // x += v (1 + ρ)
  cv_kf.predict(2.0);
  EXPECT_GT(cv_kf.box().cx() - 120.0, damped.box().cx() - 120.0); // damping predicts shorter
}

} // namespace
} // namespace motiontrack
