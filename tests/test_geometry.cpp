#include "pipeline/common/geometry.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/detect/crop.h"
#include "pipeline/detect/score_window.h"
#include "pipeline/motion/homography_fit.h"

namespace motiontrack {
namespace {

TEST(Geometry, IouOfKnownBoxes) {
  EXPECT_DOUBLE_EQ(iou({0, 0, 10, 10}, {0, 0, 10, 10}), 1.0);
  EXPECT_DOUBLE_EQ(iou({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(iou({0, 0, 10, 10}, {20, 20, 5, 5}), 0.0);
  EXPECT_DOUBLE_EQ(iou({0, 0, 0, 10}, {0, 0, 10, 10}), 0.0);
  EXPECT_DOUBLE_EQ(fraction_covered({0, 0, 10, 10}, {5, 0, 100, 100}), 0.5);
}

TEST(Geometry, ABoxIsClippedToTheFrameAndRefusedOnlyWhollyOutside) {
  const auto c = clipped_to_frame(Box{620, 100, 20.43, 30}, 640, 480);
  ASSERT_TRUE(c);
  EXPECT_DOUBLE_EQ(c->x, 620);
  EXPECT_DOUBLE_EQ(c->w, 20);
  EXPECT_DOUBLE_EQ(c->h, 30);
  const auto left = clipped_to_frame(Box{-10, -5, 30, 30}, 640, 480);
  ASSERT_TRUE(left);
  EXPECT_DOUBLE_EQ(left->x, 0);
  EXPECT_DOUBLE_EQ(left->w, 20);
  EXPECT_DOUBLE_EQ(left->h, 25);
  EXPECT_FALSE(clipped_to_frame(Box{640, 10, 20, 20}, 640, 480)) << "touching the edge only";
  EXPECT_FALSE(clipped_to_frame(Box{10, 10, 0, 20}, 640, 480));
  EXPECT_FALSE(clipped_to_frame(Box{NAN, 10, 20, 20}, 640, 480));
  EXPECT_EQ(frame_refusal(Box{620, 100, 20.43, 30}, 640, 480), "");
  EXPECT_NE(frame_refusal(Box{700, 10, 20, 20}, 640, 480).find("not inside the 640x480 frame"),
            std::string::npos);
  EXPECT_NE(frame_refusal(Box{INFINITY, 10, 20, 20}, 640, 480).find("non-finite"),
            std::string::npos);
}

TEST(Geometry, CornersProjectThroughHomography) {
  // Scale by 2 about the origin, then shift by (10, -5).
  const cv::Matx33d H(2, 0, 10, 0, 2, -5, 0, 0, 1);
  const Box b{10, 20, 30, 40};
  const auto c = corners(b);
  EXPECT_EQ(c[0], cv::Point2d(10, 20));
  EXPECT_EQ(c[2], cv::Point2d(40, 60));
  const cv::Point2d p = map_point(H, c[2]);
  EXPECT_DOUBLE_EQ(p.x, 90);
  EXPECT_DOUBLE_EQ(p.y, 115);
  const Box m = map_box(H, b);
  EXPECT_DOUBLE_EQ(m.cx(), 2 * b.cx() + 10);
  EXPECT_DOUBLE_EQ(m.cy(), 2 * b.cy() - 5);
  EXPECT_DOUBLE_EQ(m.w, 60);
  EXPECT_DOUBLE_EQ(m.h, 80);
}

TEST(Geometry, RotationKeepsBoxSizeFromCorners) {
  const double a = 0.3;
  const cv::Matx33d R(std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1);
  const Box m = map_box(R, {100, 100, 40, 20});
  EXPECT_NEAR(m.w, 40, 1e-9); // edge lengths survive; an axis-aligned hull would grow
  EXPECT_NEAR(m.h, 20, 1e-9);
}

TEST(Geometry, PerspectiveMapsCentreExactly) {
  const cv::Matx33d H(1.1, 0.05, 3, -0.02, 0.95, 7, 1e-4, -2e-4, 1);
  const Box b{200, 150, 60, 80};
  const Box m = map_box(H, b);
  const cv::Point2d c = map_point(H, b.centre());
  EXPECT_NEAR(m.cx(), c.x, 1e-9);
  EXPECT_NEAR(m.cy(), c.y, 1e-9);
}

TEST(Geometry, JacobianMatchesFiniteDifferences) {
  const cv::Matx33d H(1.1, 0.05, 3, -0.02, 0.95, 7, 1e-4, -2e-4, 1);
  const cv::Point2d p(320, 240);
  const cv::Matx22d J = jacobian_at(H, p);
  const double e = 1e-4;
  const cv::Point2d dx =
      (map_point(H, p + cv::Point2d(e, 0)) - map_point(H, p - cv::Point2d(e, 0))) / (2 * e);
  const cv::Point2d dy =
      (map_point(H, p + cv::Point2d(0, e)) - map_point(H, p - cv::Point2d(0, e))) / (2 * e);
  EXPECT_NEAR(J(0, 0), dx.x, 1e-6);
  EXPECT_NEAR(J(1, 0), dx.y, 1e-6);
  EXPECT_NEAR(J(0, 1), dy.x, 1e-6);
  EXPECT_NEAR(J(1, 1), dy.y, 1e-6);
}

// Point pairs through a hand-held camera's homography on a 256x192 work
// image, with Gaussian noise of `sigma` px on the destinations.
void pairs_through(const cv::Matx33d& H, double sigma, int n, std::vector<cv::Point2f>& src,
                   std::vector<cv::Point2f>& dst) {
  cv::RNG rng(7);
  src.clear(), dst.clear();
  for (int i = 0; i < n; ++i) {
    const cv::Point2d p(rng.uniform(0.0, 256.0), rng.uniform(0.0, 192.0));
    const cv::Point2d q = map_point(H, p);
    src.emplace_back(p);
    dst.emplace_back(float(q.x + rng.gaussian(sigma)), float(q.y + rng.gaussian(sigma)));
  }
}

double reprojection_error(const cv::Matx33d& H, const std::vector<cv::Point2f>& src,
                          const std::vector<cv::Point2f>& dst) {
  double e = 0;
  for (size_t i = 0; i < src.size(); ++i) {
    const cv::Point2d d = map_point(H, src[i]) - cv::Point2d(dst[i]);
    e += d.dot(d);
  }
  return e;
}

const cv::Matx33d kHandHeld(1.012, -0.015, 4.2, 0.013, 0.995, -2.7, 2e-5, -1.5e-5, 1);

TEST(HomographyFit, RecoversAnExactHomography) {
  std::vector<cv::Point2f> src, dst;
  pairs_through(kHandHeld, 0.0, 40, src, dst);
  cv::Matx33d H;
  ASSERT_TRUE(fit_homography_least_squares(src, dst, H));
  // The points are float: the exact H is found to their rounding.
  EXPECT_LT(grid_displacement(H, kHandHeld, {256, 192}), 1e-3);
  EXPECT_DOUBLE_EQ(H(2, 2), 1.0);
}

TEST(HomographyFit, FindsOpenCVsLeastSquaresMinimumOnNoisyPoints) {
  for (const double sigma : {0.2, 0.7, 2.0}) {
    std::vector<cv::Point2f> src, dst;
    pairs_through(kHandHeld, sigma, 100, src, dst);
    cv::Matx33d ours;
    ASSERT_TRUE(fit_homography_least_squares(src, dst, ours));
    const cv::Matx33d opencv(cv::findHomography(src, dst, 0));
    // The same objective: ours is at least as low, and the two fits send
    // the work image's points to the same places.
    EXPECT_LE(reprojection_error(ours, src, dst), reprojection_error(opencv, src, dst) * (1 + 1e-9))
        << "sigma " << sigma;
    EXPECT_LT(grid_displacement(ours, opencv, {256, 192}), 1e-5) << "sigma " << sigma;
    EXPECT_GT(grid_displacement(ours, kHandHeld, {256, 192}), 0.0); // the noise is fitted
  }
}

TEST(HomographyFit, RefusesPointsThatDoNotDetermineAHomography) {
  const cv::Matx33d untouched(2, 0, 0, 0, 2, 0, 0, 0, 1);
  cv::Matx33d H = untouched;
  std::vector<cv::Point2f> src{{0, 0}, {10, 0}, {0, 10}}, dst = src;
  EXPECT_FALSE(fit_homography_least_squares(src, dst, H)) << "three pairs";
  src.push_back({10, 10});
  EXPECT_FALSE(fit_homography_least_squares(src, dst, H)) << "sizes differ";
  std::vector<cv::Point2f> line, same(12, cv::Point2f(5, 5));
  for (int i = 0; i < 12; ++i)
    line.emplace_back(float(i), float(2 * i));
  EXPECT_FALSE(fit_homography_least_squares(line, line, H)) << "collinear";
  EXPECT_FALSE(fit_homography_least_squares(same, same, H)) << "one point";
  EXPECT_EQ(cv::norm(cv::Mat(H), cv::Mat(untouched)), 0.0);
}

TEST(ScoreWindow, StandardWindowIsNumpyHanningOuter) {
  const int n = 16;
  const cv::Mat w = hann_window(n, {(n - 1) / 2.0, (n - 1) / 2.0}, 1.0);
  for (int i = 0; i < n; ++i) {
    const double h = 0.5 - 0.5 * std::cos(2 * CV_PI * i / (n - 1)); // numpy.hanning
    EXPECT_NEAR(w.at<float>(i, 3), h * (0.5 - 0.5 * std::cos(2 * CV_PI * 3 / (n - 1))), 1e-6);
  }
  EXPECT_FLOAT_EQ(w.at<float>(0, 0), 0.f);
}

TEST(ScoreWindow, NarrowerAndShiftedWindow) {
  const cv::Mat w = hann_window(16, {4.0, 10.0}, 0.5);
  cv::Point peak;
  cv::minMaxLoc(w, nullptr, nullptr, nullptr, &peak);
  EXPECT_EQ(peak, cv::Point(4, 10));
  EXPECT_FLOAT_EQ(w.at<float>(10, 9), 0.f); // 5 cells off: outside a half-width of 3.75
}

// Crops go into buffers used again (a pool per thread): one still held is
// never written by the next crop, one let go of is used again.
TEST(CropSquare, ACropStillHeldIsNeverOverwrittenAndOneDroppedIsReused) {
  cv::Mat image(120, 160, CV_8UC3);
  cv::randu(image, 0, 256);
  const cv::Mat first = crop_square(image, {40, 40}, 30, 16, cv::Scalar::all(0));
  const cv::Mat kept = first.clone();
  cv::Mat second = crop_square(image, {100, 70}, 50, 16, cv::Scalar::all(0));
  EXPECT_NE(second.data, first.data);
  EXPECT_EQ(cv::norm(first, kept, cv::NORM_INF), 0) << "a held crop was written again";
  const uchar* buffer = second.data;
  const cv::Mat expected = second.clone();
  second.release(); // nobody holds it now
  const cv::Mat third = crop_square(image, {100, 70}, 50, 16, cv::Scalar::all(0));
  EXPECT_EQ(third.data, buffer) << "a free buffer was not used again";
  EXPECT_EQ(cv::norm(third, expected, cv::NORM_INF), 0);
}

// The float crop holds the 8-bit crop's values exactly (it reproduces
// warpAffine's fixed point): inside, across the border, outside, enlarged
// and reduced (both of its ways: rows blended, taps read directly), at
// random centres and sides.
TEST(CropSquare, TheFloatCropHoldsTheEightBitCropsValuesExactly) {
  cv::RNG rng(11);
  for (int cn : {3, 1, 4}) {
    cv::Mat image(90, 130, CV_8UC(cn));
    cv::randu(image, 0, 256);
    int cases = 0;
    for (int i = 0; i < 300; ++i) {
      const cv::Point2d centre(rng.uniform(-60.0, 190.0), rng.uniform(-60.0, 150.0));
      const double side = std::exp(rng.uniform(std::log(4.0), std::log(600.0)));
      const int out = i % 3 == 0 ? 255 : rng.uniform(1, 80);
      const cv::Scalar fill(rng.uniform(0.0, 255.0), rng.uniform(0.0, 255.0),
                            rng.uniform(0.0, 255.0), rng.uniform(0.0, 255.0));
      cv::Mat got, expected;
      crop_square_float(image, centre, side, out, fill, got);
      ASSERT_EQ(got.type(), CV_MAKETYPE(CV_32F, cn));
      ASSERT_EQ(got.size(), cv::Size(out, out));
      crop_square(image, centre, side, out, fill).convertTo(expected, CV_32F);
      ASSERT_EQ(cv::norm(got, expected, cv::NORM_INF), 0)
          << cn << " channel(s), centre " << centre << ", side " << side << ", out " << out;
      ++cases;
    }
    EXPECT_EQ(cases, 300);
  }
}

// The crop a tracker makes: a real frame's size, the search crop's 255 px,
// and sides from a small target's to a large one's.
TEST(CropSquare, TheFloatSearchCropOfAFrameIsTheEightBitOne) {
  cv::Mat frame(480, 640, CV_8UC3);
  cv::randu(frame, 0, 256);
  cv::GaussianBlur(frame, frame, {5, 5}, 1.5);
  const cv::Scalar mean = cv::mean(frame);
  for (const double side : {60.3, 254.9, 255.0, 400.7, 1500.2})
    for (const cv::Point2d centre :
         {cv::Point2d(320.4, 240.6), cv::Point2d(616.3, 154.6), cv::Point2d(5.5, 470.25)}) {
      cv::Mat got, expected;
      crop_square_float(frame, centre, side, 255, mean, got);
      crop_square(frame, centre, side, 255, mean).convertTo(expected, CV_32F);
      EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0) << "side " << side << " at " << centre;
    }
}

// The detector crops straight into the network's input buffer.
TEST(CropSquare, TheFloatCropWritesIntoTheBufferItIsGiven) {
  cv::Mat image(40, 50, CV_8UC3, cv::Scalar(1, 2, 3));
  std::vector<float> buffer(21 * 21 * 3, -1.f);
  cv::Mat into(21, 21, CV_32FC3, buffer.data());
  crop_square_float(image, {25, 20}, 10, 21, cv::Scalar::all(0), into);
  EXPECT_EQ(into.data, reinterpret_cast<uchar*>(buffer.data()));
  EXPECT_EQ(buffer.front(), 1.f);
  EXPECT_EQ(buffer.back(), 3.f);
}

} // namespace
} // namespace motiontrack
