#include "pipeline/motion/homography_fit.h"

#include <cmath>

#include <Eigen/Dense>

namespace motiontrack {

namespace {

using Mat3 = Eigen::Matrix3d;
using Vec8 = Eigen::Matrix<double, 8, 1>;
using Mat8 = Eigen::Matrix<double, 8, 8>;

// Hartley's normalisation: centroid to the origin, mean distance sqrt(2).
// Isotropic, so that a residual measured in normalised destination units is
// the frame residual times one constant, and the least-squares minimiser of
// the normalised problem is the frame problem's.
bool normalising_transform(const std::vector<cv::Point2f>& p, Mat3& T) {
  double cx = 0, cy = 0;
  for (const auto& q : p)
    cx += q.x, cy += q.y;
  cx /= double(p.size()), cy /= double(p.size());
  double d = 0;
  for (const auto& q : p)
    d += std::hypot(q.x - cx, q.y - cy);
  d /= double(p.size());
  if (!(d > 1e-12))
    return false; // every point in one place
  const double s = std::sqrt(2.0) / d;
  T << s, 0, -s * cx, 0, s, -s * cy, 0, 0, 1;
  return true;
}

Eigen::Vector2d apply(const Mat3& T, const cv::Point2f& p) {
  return {T(0, 0) * p.x + T(0, 2), T(1, 1) * p.y + T(1, 2)};
}

// The direct linear transform on normalised points: the h (|h| = 1) that
// minimises the algebraic error, the eigenvector of AᵀA of least eigenvalue.
bool direct_linear_transform(const std::vector<Eigen::Vector2d>& a,
                             const std::vector<Eigen::Vector2d>& b, Mat3& H) {
  Eigen::Matrix<double, 9, 9> AtA = Eigen::Matrix<double, 9, 9>::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    const double x = a[i].x(), y = a[i].y(), u = b[i].x(), v = b[i].y();
    Eigen::Matrix<double, 9, 1> r1, r2;
    r1 << x, y, 1, 0, 0, 0, -u * x, -u * y, -u;
    r2 << 0, 0, 0, x, y, 1, -v * x, -v * y, -v;
    AtA.selfadjointView<Eigen::Lower>().rankUpdate(r1);
    AtA.selfadjointView<Eigen::Lower>().rankUpdate(r2);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(
      AtA.selfadjointView<Eigen::Lower>());
  if (eig.info() != Eigen::Success)
    return false;
  // A second null direction: the points do not determine H.
  const auto& ev = eig.eigenvalues();
  if (!(ev(1) > 1e-10 * std::max(ev(8), 1e-300)))
    return false;
  const Eigen::Matrix<double, 9, 1> h = eig.eigenvectors().col(0);
  if (!(std::abs(h(8)) > 1e-12))
    return false; // the origin (the centroid) sent to infinity
  H << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  H /= h(8);
  return true;
}

double squared_error(const Mat3& H, const std::vector<Eigen::Vector2d>& a,
                     const std::vector<Eigen::Vector2d>& b) {
  double e = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector3d q = H * a[i].homogeneous();
    e += (q.hnormalized() - b[i]).squaredNorm();
  }
  return e;
}

// Levenberg-Marquardt on the 8 free entries (h33 = 1) of the reprojection
// error, in the normalised frames.
void refine(Mat3& H, const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  double cost = squared_error(H, a, b);
  double lambda = 1e-3;
  for (int iter = 0; iter < 20 && cost > 0; ++iter) {
    Mat8 JtJ = Mat8::Zero();
    Vec8 Jtr = Vec8::Zero();
    for (size_t i = 0; i < a.size(); ++i) {
      const double x = a[i].x(), y = a[i].y();
      const double w = H(2, 0) * x + H(2, 1) * y + 1.0;
      const double u = (H(0, 0) * x + H(0, 1) * y + H(0, 2)) / w;
      const double v = (H(1, 0) * x + H(1, 1) * y + H(1, 2)) / w;
      Vec8 ju, jv;
      ju << x / w, y / w, 1 / w, 0, 0, 0, -u * x / w, -u * y / w;
      jv << 0, 0, 0, x / w, y / w, 1 / w, -v * x / w, -v * y / w;
      JtJ.selfadjointView<Eigen::Lower>().rankUpdate(ju);
      JtJ.selfadjointView<Eigen::Lower>().rankUpdate(jv);
      Jtr += ju * (u - b[i].x()) + jv * (v - b[i].y());
    }
    const Mat8 N = JtJ.selfadjointView<Eigen::Lower>();
    bool improved = false;
    while (lambda < 1e12) {
      Mat8 damped = N;
      damped.diagonal() *= 1.0 + lambda;
      const Vec8 step = damped.ldlt().solve(-Jtr);
      Mat3 next = H;
      for (int k = 0; k < 8; ++k)
        next(k / 3, k % 3) += step(k);
      const double next_cost = squared_error(next, a, b);
      if (std::isfinite(next_cost) && next_cost < cost) {
        const double gain = cost - next_cost;
        H = next, cost = next_cost, lambda = std::max(lambda / 10, 1e-12);
        improved = gain > 1e-14 * cost && step.norm() > 1e-14 * (1 + H.norm());
        break;
      }
      lambda *= 10;
    }
    if (!improved)
      break; // converged, or no downhill step left
  }
}

} // namespace

bool fit_homography_least_squares(const std::vector<cv::Point2f>& src,
                                  const std::vector<cv::Point2f>& dst, cv::Matx33d& H) {
  if (src.size() < 4 || src.size() != dst.size())
    return false;
  Mat3 Ts, Td;
  if (!normalising_transform(src, Ts) || !normalising_transform(dst, Td))
    return false;
  std::vector<Eigen::Vector2d> a(src.size()), b(dst.size());
  for (size_t i = 0; i < src.size(); ++i)
    a[i] = apply(Ts, src[i]), b[i] = apply(Td, dst[i]);
  Mat3 Hn;
  if (!direct_linear_transform(a, b, Hn))
    return false;
  refine(Hn, a, b);
  const Mat3 Hf = Td.inverse() * Hn * Ts;
  if (!Hf.allFinite() || !(std::abs(Hf(2, 2)) > 1e-12))
    return false;
  const Mat3 out = Hf / Hf(2, 2);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      H(r, c) = out(r, c);
  return true;
}

} // namespace motiontrack
