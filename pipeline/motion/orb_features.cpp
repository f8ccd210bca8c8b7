#include "pipeline/motion/orb_features.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "pipeline/common/cpu_features.h"
#include "pipeline/motion/orb_descriptor_kernels.h"

namespace motiontrack {

namespace {

// The half-widths of the rows of a discrete disc of radius r that is the
// same when transposed: the rows nearer the centre than r/sqrt(2) rounded
// from the circle, the others (steeper, where rounding would make the disc
// lopsided) the transpose of those.
std::vector<int> disc_half_widths(int r) {
  std::vector<int> w(size_t(r) + 1);
  const double diagonal = r * std::sqrt(2.0) / 2;
  const int flat = int(std::floor(diagonal + 1)); // rows rounded from the circle
  std::vector<int> rounded(size_t(flat) + 2, 0);
  for (int v = 0; v <= flat && v <= r; ++v)
    rounded[size_t(v)] = int(std::lround(std::sqrt(double(r * r - v * v))));
  const int steep = int(std::ceil(diagonal)); // rows from here on: transposed
  for (int v = 0; v < steep && v <= r; ++v)
    w[size_t(v)] = rounded[size_t(v)];
  for (int v = steep; v <= r; ++v) {
    // The widest column u whose rounded half-height reaches row v.
    int u = 0;
    while (u + 1 <= flat && rounded[size_t(u + 1)] >= v)
      ++u;
    w[size_t(v)] = u;
  }
  return w;
}

} // namespace

namespace orb_descriptor_detail {

void describe_portable(const unsigned char* centre, int step, float a, float b, const float* px,
                       const float* py, unsigned char* desc) {
  for (int i = 0; i < kPoints / 16; ++i) {
    int bits = 0;
    for (int q = 0; q < 8; ++q) {
      int value[2];
      for (int e = 0; e < 2; ++e) {
        // Each point rounded to a pixel, half to even, as cvRound.
        const int at = 16 * i + 2 * q + e;
        const float x = px[at] * a - py[at] * b;
        const float y = px[at] * b + py[at] * a;
        value[e] = centre[cvRound(y) * step + cvRound(x)];
      }
      bits |= int(value[0] < value[1]) << q;
    }
    desc[i] = (unsigned char)bits;
  }
}

} // namespace orb_descriptor_detail

OrbFeatures::OrbFeatures(const OrbParams& params)
    : params_(params),
      orb_(cv::ORB::create(params.features, 1.2f, params.levels, params.edge, 0, 2,
                           cv::ORB::FAST_SCORE, params.patch, params.fast_threshold)),
      half_width_(disc_half_widths(params.patch / 2)) {
  // The orientation reads the disc round each keypoint in the image itself:
  // the edge filter must keep the disc inside.
  CV_Assert(params.levels >= 1 && params.patch >= 2 && params.edge >= params.patch / 2);
  // ORB's test pattern for a patch side other than 31 (for 31 it uses a
  // learnt table, and OpenCV's own compute is used): 512 points drawn from
  // a fixed seed, x then y, uniform over the patch.
  if (params_.patch != 31) {
    cv::RNG rng(0x34985739);
    const int r = params_.patch / 2;
    for (int i = 0; i < orb_descriptor_detail::kPoints; ++i) {
      const int x = rng.uniform(-r, r + 1);
      const int y = rng.uniform(-r, r + 1);
      pattern_x_.push_back(float(x));
      pattern_y_.push_back(float(y));
    }
  }
}

void OrbFeatures::describe(const cv::Mat& grey, const std::vector<cv::KeyPoint>& keypoints,
                           cv::Mat& descriptors) {
  // ORB's layout, so that its blur gives its values: the image inside a
  // mirrored border, blurred in place there (a blur of the image alone
  // differs in 1 or 2 bits of a quarter of the descriptors).
  constexpr int kHarrisBlock = 9;
  const int border = std::max(params_.edge, std::max(params_.patch / 2, kHarrisBlock / 2)) + 1;
  cv::copyMakeBorder(grey, bordered_, border, border, border, border, cv::BORDER_REFLECT_101);
  cv::Mat blurred = bordered_(cv::Rect(border, border, grey.cols, grey.rows));
  cv::GaussianBlur(blurred, blurred, cv::Size(7, 7), 2, 2, cv::BORDER_REFLECT_101);
  descriptors.create(int(keypoints.size()), 32, CV_8U);
  const int step = int(blurred.step);
  const bool avx2 = cpu_has_avx2();
  for (size_t j = 0; j < keypoints.size(); ++j) {
    const cv::KeyPoint& k = keypoints[j];
    // The pattern rotated by the keypoint's angle, in float, as ORB does.
    const float angle = k.angle * float(CV_PI / 180.f);
    const float a = std::cos(angle), b = std::sin(angle);
    const uchar* centre = blurred.ptr<uchar>(cvRound(k.pt.y)) + cvRound(k.pt.x);
    uchar* desc = descriptors.ptr<uchar>(int(j));
#if defined(MOTIONTRACK_AVX2_KERNELS)
    if (avx2) {
      orb_descriptor_detail::describe_avx2(centre, step, a, b, pattern_x_.data(), pattern_y_.data(),
                                           desc);
      continue;
    }
#endif
    orb_descriptor_detail::describe_portable(centre, step, a, b, pattern_x_.data(),
                                             pattern_y_.data(), desc);
  }
}

float OrbFeatures::orientation(const cv::Mat& grey, cv::Point at) const {
  const int r = params_.patch / 2;
  int m01 = 0, m10 = 0; // first moments about the keypoint
  for (int v = -r; v <= r; ++v) {
    const unsigned char* row = grey.ptr<unsigned char>(at.y + v) + at.x;
    const int w = half_width_[size_t(std::abs(v))];
    for (int u = -w; u <= w; ++u) {
      m10 += u * row[u];
      m01 += v * row[u];
    }
  }
  return cv::fastAtan2(float(m01), float(m10));
}

void OrbFeatures::detect_and_compute(const cv::Mat& grey, const cv::Mat& mask,
                                     std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors) {
  if (params_.levels != 1) {
    orb_->detectAndCompute(grey, mask, keypoints, descriptors);
    return;
  }
  // ORB's own steps for one level, in its order (OpenCV 4.6, orb.cpp).
  fast_.detect(grey, params_.fast_threshold, keypoints);
  cv::KeyPointsFilter::runByPixelsMask(keypoints, mask);
  cv::KeyPointsFilter::runByImageBorder(keypoints, grey.size(), params_.edge);
  cv::KeyPointsFilter::retainBest(keypoints, params_.features);
  for (cv::KeyPoint& k : keypoints) {
    k.octave = 0;
    k.size = float(params_.patch);
    k.angle = orientation(grey, cv::Point(k.pt));
  }
  if (keypoints.empty()) {
    descriptors.release();
    return;
  }
  if (pattern_x_.empty())
    orb_->compute(grey, keypoints, descriptors);
  else
    describe(grey, keypoints, descriptors);
}

} // namespace motiontrack
