#include "pipeline/track/kalman_filter.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

namespace motiontrack {

KalmanFilter::KalmanFilter(const KalmanParams& params, const Box& box) : params_(params) {
  s_ << box.cx(), box.cy(), box.w, box.h, 0.0, 0.0;
  const double sc = scale();
  V_.setZero();
  V_(0, 0) = V_(1, 1) = std::pow(params_.r_pos * sc, 2);
  V_(2, 2) = std::pow(params_.r_size * box.w, 2);
  V_(3, 3) = std::pow(params_.r_size * box.h, 2);
  V_(4, 4) = V_(5, 5) = std::pow(params_.init_vel * sc, 2);
}

double KalmanFilter::scale() const {
  return std::sqrt(std::max(1.0, s_(2) * s_(3)));
}

void KalmanFilter::predict(double dt) {
  Eigen::Matrix<double, 6, 6> F = Eigen::Matrix<double, 6, 6>::Identity();
  const double rho = params_.velocity_damping;
  // Σ ρ^i for i < dt (= dt for constant velocity), continuous in dt.
  const double reach = rho >= 1.0 ? dt : (1.0 - std::pow(rho, dt)) / (1.0 - rho);
  F(0, 4) = F(1, 5) = reach;                                // x += vx·dt, y += vy·dt
  F(4, 4) = F(5, 5) = rho >= 1.0 ? 1.0 : std::pow(rho, dt); // v ← ρ^dt v

  // Q: piecewise white acceleration for (x, vx) and (y, vy); random walk for w, h.
  const double qa = std::pow(params_.q_accel * scale(), 2);
  StateCov Q = StateCov::Zero();
  for (int i = 0; i < 2; ++i) {
    Q(i, i) = qa * dt * dt * dt / 3;
    Q(i, i + 4) = Q(i + 4, i) = qa * dt * dt / 2;
    Q(i + 4, i + 4) = qa * dt;
  }
  Q(2, 2) = std::pow(params_.q_size * s_(2), 2) * dt;
  Q(3, 3) = std::pow(params_.q_size * s_(3), 2) * dt;

  s_ = F * s_;                     // s = F s (predicted state)
  V_ = F * V_ * F.transpose() + Q; // V = F V Fᵀ + Q (predicted covariance)
}

void KalmanFilter::update(const Box& measured) {
  Eigen::Matrix<double, 4, 6> Hm = Eigen::Matrix<double, 4, 6>::Zero();
  Hm(0, 0) = Hm(1, 1) = Hm(2, 2) = Hm(3, 3) = 1; // observes cx, cy, w, h
  Measurement z;
  z << measured.cx(), measured.cy(), measured.w, measured.h;
  const double sc = scale();
  Eigen::Matrix4d R = Eigen::Matrix4d::Zero();
  R(0, 0) = R(1, 1) = std::pow(params_.r_pos * sc, 2);
  R(2, 2) = std::pow(params_.r_size * s_(2), 2);
  R(3, 3) = std::pow(params_.r_size * s_(3), 2);

  const Eigen::Matrix4d S = Hm * V_ * Hm.transpose() + R; // innovation covariance
  const Eigen::Matrix<double, 6, 4> K =
      V_ * Hm.transpose() * S.llt().solve(Eigen::Matrix4d::Identity()); // K = V Hᵀ S⁻¹
  s_ += K * (z - Hm * s_);                                              // s = s + K (z − H s)
  V_ = (StateCov::Identity() - K * Hm) * V_;                            // V = (I − K H) V
  V_ = (V_ + V_.transpose()) / 2; // keep it symmetric against rounding
}

} // namespace motiontrack
