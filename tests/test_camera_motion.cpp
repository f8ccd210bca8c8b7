#include "pipeline/motion/binary_match.h"
#include "pipeline/motion/camera_motion.h"

#include <chrono>
#include <cstring>
#include <tuple>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/common/cpu_features.h"
#include "pipeline/common/geometry.h"
#include "pipeline/motion/fast_corners.h"
#include "pipeline/motion/grey_halve.h"
#include "pipeline/motion/orb_descriptor_kernels.h"
#include "pipeline/motion/orb_features.h"
#include "pipeline/motion/shi_tomasi.h"
#include "tests/synthetic_footage.h"

namespace motiontrack {
namespace {

cv::Mat warp(const cv::Mat& img, const cv::Matx33d& H) {
  cv::Mat out;
  cv::warpPerspective(img, out, H, img.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return out;
}

// Known warps of one frame of footage: the synthetic scene's first frame,
// and a real frame of vot_book when ../shared has it.
class CameraMotionOn : public ::testing::TestWithParam<std::string> {
protected:
  cv::Mat first_frame() const {
    const std::string dir = test::footage_dir(GetParam(), 1, 2);
    const cv::Mat img = cv::imread(dir + "/00000001.jpg");
    EXPECT_FALSE(img.empty()) << dir;
    return img;
  }
  // The first frame in grey, at full size and at the 256 px work width.
  std::pair<cv::Mat, cv::Mat> first_grey_and_work() const {
    cv::Mat grey, work;
    cv::cvtColor(first_frame(), grey, cv::COLOR_BGR2GRAY);
    cv::resize(grey, work, cv::Size(256, grey.rows * 256 / grey.cols), 0, 0, cv::INTER_AREA);
    return {grey, work};
  }
};

TEST_P(CameraMotionOn, RecoversKnownWarp) {
  const cv::Mat ref = first_frame();
  ASSERT_FALSE(ref.empty());
  // Small rotation, zoom, shift and a little perspective: a hand-held camera.
  const double a = 0.01;
  const cv::Matx33d H(1.01 * std::cos(a), -std::sin(a), 9.0, std::sin(a), 1.01 * std::cos(a), -6.0,
                      1e-5, -5e-6, 1.0);
  const cv::Mat cur = warp(ref, H);

  for (const auto& [features, flow] : {std::pair{true, true}, {true, false}, {false, true}})
    for (const bool exact_area : {false, true}) {
      CameraMotionParams p;
      p.use_features = features;
      p.use_flow = flow;
      p.features_on_demand = false; // both kinds on every frame: each is checked
      p.exact_area = exact_area;
      CameraMotion cm(p);
      cm.set_reference(ref, {});
      const MotionEstimate est = cm.estimate(cur, {});
      EXPECT_TRUE(est.applied) << "features " << features << " flow " << flow << " area "
                               << exact_area;
      // Flow vectors are sub-pixel: every grid point within 0.5 px. ORB
      // keypoints sit on the integer grid of a downscaled pyramid level, so
      // features alone are held to 2 px on average (they bring robustness).
      if (flow)
        EXPECT_LT(grid_displacement(est.H, H, ref.size()), 0.5) << "features " << features;
      else
        EXPECT_LT(grid_displacement(est.H, H, ref.size(), true), 2.0) << "features only";
      if (features) {
        EXPECT_GT(est.feature_matches, 20);
      }
      if (flow) {
        EXPECT_GT(est.flow_vectors, 20);
      }
    }
}

// A hand-held warp on which RHO settles on a 4-point sample's consensus, and
// the estimate of it by a fresh CameraMotion with these parameters.
const cv::Matx33d kSampleBoundWarp(0.995, -0.012, -7.0, 0.012, 0.995, 4.0, -8e-6, 6e-6, 1.0);

MotionEstimate estimate_of_warp(const cv::Mat& ref, const cv::Matx33d& H,
                                const CameraMotionParams& p) {
  CameraMotion cm(p);
  cm.set_reference(ref, {});
  return cm.estimate(warp(ref, H), {});
}

// LO-RANSAC (`lo_ransac: true`, off by default) against RHO with no refit
// round. On this warp RHO settles on a 4-point sample's consensus (fewer
// inliers, about 1 px off at a corner); LO-RANSAC re-fits its best models on
// their inliers and keeps the whole background, within 0.5 px.
TEST_P(CameraMotionOn, LoRansacKeepsTheWholeConsensus) {
  const cv::Mat ref = first_frame();
  ASSERT_FALSE(ref.empty());
  const cv::Matx33d& H = kSampleBoundWarp;
  MotionEstimate est[2];
  for (const bool lo_ransac : {true, false}) {
    CameraMotionParams p;
    p.lo_ransac = lo_ransac;
    p.refit_rounds = 0;
    est[lo_ransac] = estimate_of_warp(ref, H, p);
    ASSERT_TRUE(est[lo_ransac].applied) << "lo_ransac " << lo_ransac;
  }
  EXPECT_LT(grid_displacement(est[1].H, H, ref.size()), 0.5);
  EXPECT_LT(grid_displacement(est[0].H, H, ref.size()), 1.5);
  EXPECT_GE(est[1].inliers, est[0].inliers);
  EXPECT_LE(grid_displacement(est[1].H, H, ref.size()), grid_displacement(est[0].H, H, ref.size()));
}

// refit_rounds (1 by default): on the same warp, RHO's fit refitted on the
// flow vectors its least-squares refit explains comes as close as
// LO-RANSAC's, while RHO's consensus, and so whether the fit is applied,
// stays as it was.
TEST_P(CameraMotionOn, RefittingOnTheRefitsConsensusMakesRhoPrecise) {
  const cv::Mat ref = first_frame();
  ASSERT_FALSE(ref.empty());
  const cv::Matx33d& H = kSampleBoundWarp;
  MotionEstimate est[2];
  for (const int rounds : {0, 1}) {
    CameraMotionParams p;
    p.refit_rounds = rounds;
    est[rounds] = estimate_of_warp(ref, H, p);
    ASSERT_TRUE(est[rounds].applied) << "rounds " << rounds;
  }
  EXPECT_EQ(est[1].inliers, est[0].inliers);
  EXPECT_LT(grid_displacement(est[1].H, H, ref.size()), 0.5);
  EXPECT_LE(grid_displacement(est[1].H, H, ref.size()), grid_displacement(est[0].H, H, ref.size()));
}

// ORB on demand: a frame LK fits alone gets no ORB (and the same H as with
// it, within the same bound); a jump LK cannot follow from its start gets ORB's matches.
TEST_P(CameraMotionOn, ComputesFeaturesOnlyWhenFlowAloneCannotFit) {
  const cv::Mat ref = first_frame();
  ASSERT_FALSE(ref.empty());
  const cv::Matx33d small(1, 0, 6, 0, 1, -4, 0, 0, 1);
  CameraMotionParams p;
  p.features_on_demand = true;
  CameraMotion on_demand(p);
  on_demand.set_reference(ref, {});
  const MotionEstimate est = on_demand.estimate(warp(ref, small), {});
  ASSERT_TRUE(est.applied);
  EXPECT_EQ(est.feature_matches, 0);
  EXPECT_GT(est.flow_vectors, 20);
  EXPECT_LT(grid_displacement(est.H, small, ref.size()), 0.5);
  p.features_on_demand = false;
  CameraMotion every_frame(p);
  every_frame.set_reference(ref, {});
  const MotionEstimate both = every_frame.estimate(warp(ref, small), {});
  ASSERT_TRUE(both.applied);
  EXPECT_GT(both.feature_matches, 20);
  // RANSAC's inlier set among the flow vectors may differ with ORB's
  // matches in the draw; both fits are held to the same bound.
  EXPECT_LT(grid_displacement(both.H, small, ref.size()), 0.5);

  // A quarter of the frame's width in one step: beyond LK's pyramid.
  const cv::Matx33d jump(1, 0, ref.cols / 4.0, 0, 1, 0, 0, 0, 1);
  p.features_on_demand = true;
  CameraMotion rescued(p);
  rescued.set_reference(ref, {});
  const MotionEstimate far = rescued.estimate(warp(ref, jump), {});
  EXPECT_GT(far.feature_matches, 10);
}

// The slice hand-over reuses the frame's ORB features as the reference's:
// when that frame skipped ORB, promote_current computes them, so a later
// jump still finds matches.
TEST_P(CameraMotionOn, APromotedFrameThatSkippedFeaturesStillMatches) {
  const cv::Mat ref = first_frame();
  ASSERT_FALSE(ref.empty());
  CameraMotionParams p;
  p.features_on_demand = true;
  CameraMotion cm(p);
  cm.set_reference(ref, {});
  const cv::Matx33d small(1, 0, 3, 0, 1, 2, 0, 0, 1);
  const cv::Mat cur = warp(ref, small);
  ASSERT_EQ(cm.estimate(cur, {}).feature_matches, 0);
  cm.promote_current({});
  const cv::Matx33d jump(1, 0, ref.cols / 4.0, 0, 1, 0, 0, 0, 1);
  EXPECT_GT(cm.estimate(warp(cur, jump), {}).feature_matches, 10);
}

TEST_P(CameraMotionOn, IgnoresAMovingTargetInsideItsBox) {
  const cv::Mat ref = first_frame();
  ASSERT_FALSE(ref.empty());
  const cv::Matx33d H(1, 0, 5, 0, 1, 3, 0, 0, 1);
  cv::Mat cur = warp(ref, H);
  // A large patch that moves on its own, against the camera.
  const Box target{200, 150, 160, 140};
  ref(cv::Rect(200, 150, 160, 140)).copyTo(cur(cv::Rect(170, 170, 160, 140)));
  CameraMotion cm(CameraMotionParams{});
  cm.set_reference(ref, {target});
  const Box in_cur{170, 170, 160, 140};
  const MotionEstimate est = cm.estimate(cur, {in_cur});
  ASSERT_TRUE(est.applied);
  EXPECT_LT(grid_displacement(est.H, H, ref.size()), 0.5);
}

// corner_level 1: the reference's corners found on the half-size level of
// its pyramid (a quarter of the cost), scaled back. They keep to the
// background and to the minimum distance on the work image, and LK's vectors
// from them fit a known warp as precisely as the default's. Level 3, deeper
// than the 3-level pyramid, is made by halvings; on its 32 px image only the
// background rule and the spacing are held.
TEST_P(CameraMotionOn, CornersOfACoarserLevelKeepToTheBackgroundAndFitAsPrecisely) {
  const cv::Mat ref = first_frame();
  ASSERT_FALSE(ref.empty());
  const cv::Matx33d H(1.008, -0.01, 6.0, 0.01, 1.008, -4.0, 6e-6, -4e-6, 1.0);
  const cv::Mat cur = warp(ref, H);
  const Box target{200, 150, 160, 140};
  for (const int level : {0, 1, 2, 3}) {
    CameraMotionParams p;
    p.use_features = false; // LK's vectors alone decide
    p.corner_level = level;
    CameraMotion cm(p);
    cm.set_reference(ref, {target});
    const auto& corners = cm.reference_corners();
    EXPECT_GT(corners.size(), level < 2 ? 60u : level < 3 ? 40u : 10u) << "level " << level;
    const double s = cm.work_scale(), mx = target.w * p.box_margin, my = target.h * p.box_margin;
    const cv::Rect2d kept_out((target.x - mx) * s, (target.y - my) * s, (target.w + 2 * mx) * s,
                              (target.h + 2 * my) * s);
    for (size_t i = 0; i < corners.size(); ++i) {
      EXPECT_FALSE(kept_out.contains(corners[i])) << "level " << level << " " << corners[i];
      for (size_t j = 0; j < i; ++j)
        EXPECT_GE(cv::norm(corners[i] - corners[j]), 8.0 - 1e-4) << "level " << level;
    }
    if (level == 3)
      continue;
    const MotionEstimate est = cm.estimate(cur, {map_box(H, target)});
    ASSERT_TRUE(est.applied) << "level " << level;
    EXPECT_GT(est.flow_vectors, 30) << "level " << level;
    EXPECT_LT(grid_displacement(est.H, H, ref.size()), 0.5) << "level " << level;
  }
}

// The matcher of our own gives exactly the pairs that OpenCV's brute-force
// matcher and the ratio test gave before it: on ORB's descriptors of two
// views of the footage, and on short random descriptors, where equal
// distances are common (the first of them must win, as in OpenCV).
std::vector<std::pair<int, int>> opencv_ratio_matches(const cv::Mat& q, const cv::Mat& t,
                                                      double ratio) {
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_HAMMING).knnMatch(q, t, knn, 2);
  std::vector<std::pair<int, int>> out;
  for (const auto& m : knn)
    if (m.size() == 2 && !(m[0].distance >= ratio * m[1].distance))
      out.emplace_back(m[0].queryIdx, m[0].trainIdx);
  return out;
}

TEST_P(CameraMotionOn, RatioMatchesAreOpenCvsBruteForceMatches) {
  const cv::Mat a = first_frame();
  const cv::Mat b = warp(a, cv::Matx33d(1.02, 0.01, 6, -0.01, 1.0, -4, 0, 0, 1));
  const auto orb = cv::ORB::create(300);
  std::vector<cv::KeyPoint> ka, kb;
  cv::Mat da, db;
  orb->detectAndCompute(a, cv::noArray(), ka, da);
  orb->detectAndCompute(b, cv::noArray(), kb, db);
  ASSERT_GT(da.rows, 100);
  ASSERT_GT(db.rows, 100);
  for (const double ratio : {0.6, 0.8, 1.0}) {
    const auto ours = ratio_matches(da, db, ratio);
    EXPECT_EQ(ours, opencv_ratio_matches(da, db, ratio)) << "ratio " << ratio;
    EXPECT_FALSE(ours.empty());
  }
}

TEST(RatioMatches, TiesGoToTheFirstAsInOpenCv) {
  cv::RNG rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    cv::Mat q(40, 8, CV_8U), t(30 + trial, 8, CV_8U);
    rng.fill(q, cv::RNG::UNIFORM, 0, 4); // few bits set: many equal distances
    rng.fill(t, cv::RNG::UNIFORM, 0, 4);
    for (const double ratio : {0.8, 1.0, 1.5})
      EXPECT_EQ(ratio_matches(q, t, ratio), opencv_ratio_matches(q, t, ratio))
          << "trial " << trial << ", ratio " << ratio;
  }
  // Fewer than two to choose from: no pair (OpenCV's matches have one element).
  const cv::Mat one(1, 32, CV_8U, cv::Scalar(5));
  EXPECT_TRUE(ratio_matches(one, one, 0.8).empty());
  EXPECT_THROW(ratio_matches(cv::Mat(2, 12, CV_8U), cv::Mat(2, 12, CV_8U), 0.8),
               std::invalid_argument);
}

// The corners of our own are OpenCV's goodFeaturesToTrack's, the same list
// in the same order: on the footage at the work size and at full size, with
// and without a mask, on a view into a larger image (whose borders are its
// own, mirrored, as on a copy), with the settings camera motion uses and
// others.
std::vector<cv::Point2f> opencv_corners(const cv::Mat& grey, const cv::Mat& mask, int max_corners,
                                        double quality, double min_distance) {
  std::vector<cv::Point2f> c;
  cv::goodFeaturesToTrack(grey, c, max_corners, quality, min_distance, mask);
  return c;
}

TEST_P(CameraMotionOn, ShiTomasiCornersAreOpenCvsGoodFeaturesToTrack) {
  ASSERT_FALSE(first_frame().empty());
  const auto [grey, work] = first_grey_and_work();
  ShiTomasiCorners ours;
  for (const cv::Mat& img : {work, grey, cv::Mat(grey, cv::Rect(7, 5, 301, 203))}) {
    cv::Mat mask(img.size(), CV_8U, cv::Scalar(255));
    mask(cv::Rect(img.cols / 3, img.rows / 4, img.cols / 3, img.rows / 2)).setTo(0);
    for (const cv::Mat& m : {cv::Mat(), mask})
      for (const auto& [max_corners, quality, min_distance] : {std::tuple{100, 0.01, 8.0},
                                                               {0, 0.05, 3.0},
                                                               {50, 0.01, 0.0},
                                                               {300, 0.001, 1.5},
                                                               {200, 0.01, 2.5}}) {
        std::vector<cv::Point2f> c;
        ours.detect(img, m, max_corners, quality, min_distance, c);
        // A view's borders are its own, mirrored: OpenCV's on a copy of it.
        const auto expected = opencv_corners(img.clone(), m, max_corners, quality, min_distance);
        EXPECT_FALSE(expected.empty());
        EXPECT_EQ(c, expected) << img.size() << " mask " << !m.empty() << " max " << max_corners
                               << " quality " << quality << " distance " << min_distance;
      }
  }
}

TEST(ShiTomasiCorners, FindOpenCvsCornersOnNoiseAndNoneWhereThereAreNone) {
  ShiTomasiCorners ours;
  std::vector<cv::Point2f> c;
  cv::RNG rng(11);
  for (const cv::Size size : {cv::Size(64, 48), cv::Size(17, 9), cv::Size(3, 3)}) {
    cv::Mat noise(size, CV_8U);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
    ours.detect(noise, {}, 40, 0.01, 4, c);
    EXPECT_EQ(c, opencv_corners(noise, {}, 40, 0.01, 4)) << size;
  }
  ours.detect(cv::Mat(40, 40, CV_8U, cv::Scalar(90)), {}, 10, 0.01, 4, c);
  EXPECT_TRUE(c.empty()) << "a flat image";
  ours.detect(cv::Mat(2, 40, CV_8U, cv::Scalar(90)), {}, 10, 0.01, 4, c);
  EXPECT_TRUE(c.empty()) << "no interior pixel";
  cv::Mat checker(40, 40, CV_8U);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x)
      checker.at<uchar>(y, x) = ((x / 8 + y / 8) % 2) * 200;
  ours.detect(checker, cv::Mat(40, 40, CV_8U, cv::Scalar(0)), 10, 0.01, 4, c);
  EXPECT_TRUE(c.empty()) << "a mask that allows nothing";
  ours.detect(checker, {}, 10, 0.01, 4, c);
  EXPECT_EQ(c, opencv_corners(checker, {}, 10, 0.01, 4)) << "equal values: ties";
}

// Our FAST is cv::FAST with non-maximum suppression: the same keypoints, in
// the same order, with the same responses, sizes and angles.
void expect_same_keypoints(const std::vector<cv::KeyPoint>& ours,
                           const std::vector<cv::KeyPoint>& theirs, const std::string& what) {
  ASSERT_EQ(ours.size(), theirs.size()) << what;
  for (size_t i = 0; i < ours.size(); ++i) {
    ASSERT_EQ(ours[i].pt, theirs[i].pt) << what << " keypoint " << i;
    ASSERT_EQ(ours[i].response, theirs[i].response) << what << " keypoint " << i;
    ASSERT_EQ(ours[i].size, theirs[i].size) << what << " keypoint " << i;
    ASSERT_EQ(ours[i].angle, theirs[i].angle) << what << " keypoint " << i;
    ASSERT_EQ(ours[i].octave, theirs[i].octave) << what << " keypoint " << i;
  }
}

TEST(FastCorners, AreOpenCvsFastOnNoiseAtEveryThresholdAndSize) {
  FastCorners ours;
  std::vector<cv::KeyPoint> a, b;
  cv::RNG rng(17);
  cv::Mat big(203, 301, CV_8U);
  rng.fill(big, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(big, big, cv::Size(3, 3), 0.8); // corners of every score
  for (const cv::Rect r :
       {cv::Rect(0, 0, 301, 203), cv::Rect(5, 3, 256, 144), cv::Rect(1, 2, 38, 7),
        cv::Rect(0, 0, 7, 7), cv::Rect(3, 3, 6, 40), cv::Rect(2, 9, 71, 33), cv::Rect(0, 0, 40, 6)})
    for (const int t : {0, 1, 5, 10, 20, 40, 90, 254, 255}) {
      const cv::Mat view = big(r);
      ours.detect(view, t, a);
      cv::FAST(view, b, t, true);
      expect_same_keypoints(a, b,
                            "threshold " + std::to_string(t) + " on " + std::to_string(r.width) +
                                "x" + std::to_string(r.height));
    }
  // Above 255 no difference can pass (cv::FAST's vector path wraps such a
  // threshold to a byte and finds corners).
  ours.detect(big, 300, a);
  EXPECT_TRUE(a.empty());
  cv::Mat flat(60, 80, CV_8U, cv::Scalar(128));
  ours.detect(flat, 20, a);
  EXPECT_TRUE(a.empty());
  cv::Mat plateaus(64, 96, CV_8U); // equal scores side by side suppress each other
  for (int y = 0; y < plateaus.rows; ++y)
    for (int x = 0; x < plateaus.cols; ++x)
      plateaus.at<uchar>(y, x) = uchar(((x / 6 + y / 6) % 2) * 200 + 20);
  ours.detect(plateaus, 20, a);
  cv::FAST(plateaus, b, 20, true);
  expect_same_keypoints(a, b, "plateaus");
}

TEST_P(CameraMotionOn, FastCornersAndOrbFeaturesAreOpenCvsOnTheFootage) {
  ASSERT_FALSE(first_frame().empty());
  const auto [grey, work] = first_grey_and_work();
  FastCorners fast;
  std::vector<cv::KeyPoint> a, b;
  for (const cv::Mat& img : {work, grey})
    for (const int t : {10, 20, 30}) {
      fast.detect(img, t, a);
      cv::FAST(img, b, t, true);
      EXPECT_FALSE(b.empty());
      expect_same_keypoints(a, b, "FAST " + std::to_string(t));
    }
  // ORB as camera motion runs it (one level, a target's box masked out), and
  // at other sizes: the keypoints, their orientations and the descriptors.
  cv::Mat mask(work.size(), CV_8U, cv::Scalar(255));
  mask(cv::Rect(work.cols / 3, work.rows / 4, work.cols / 4, work.rows / 3)).setTo(0);
  for (const auto& [features, patch, edge] :
       {std::tuple{100, 15, 15}, {500, 15, 15}, {60, 31, 31}, {100, 21, 17}})
    for (const cv::Mat& m : {cv::Mat(), mask}) {
      OrbFeatures ours(OrbParams{features, 1, edge, patch, 20});
      const auto theirs =
          cv::ORB::create(features, 1.2f, 1, edge, 0, 2, cv::ORB::FAST_SCORE, patch, 20);
      cv::Mat da, db;
      ours.detect_and_compute(work, m, a, da);
      theirs->detectAndCompute(work, m, b, db);
      const std::string what = "ORB " + std::to_string(features) + " patch " +
                               std::to_string(patch) + (m.empty() ? "" : " masked");
      EXPECT_FALSE(b.empty()) << what;
      expect_same_keypoints(a, b, what);
      ASSERT_EQ(da.size(), db.size()) << what;
      EXPECT_EQ(cv::norm(da, db, cv::NORM_INF), 0) << what;
    }
}

// ORB's descriptor kernel, AVX2 against the portable loop: the same bits
// for random images, angles and patterns (points up to 10 pixels out).
TEST(OrbDescriptor, TheAvx2KernelIsThePortableLoop) {
#if defined(__x86_64__)
  if (!cpu_has_avx2())
    GTEST_SKIP() << "no AVX2 on this CPU";
  cv::RNG rng(23);
  cv::Mat img(41, 57, CV_8U);
  std::vector<float> px(orb_descriptor_detail::kPoints), py(px.size());
  for (int trial = 0; trial < 200; ++trial) {
    rng.fill(img, cv::RNG::UNIFORM, 0, 256);
    for (size_t i = 0; i < px.size(); ++i)
      px[i] = float(rng.uniform(-7, 8)), py[i] = float(rng.uniform(-7, 8));
    const float angle = float(rng.uniform(0.0, 2 * CV_PI));
    const float a = std::cos(angle), b = std::sin(angle);
    const uchar* centre = img.ptr<uchar>(20) + 28;
    unsigned char ours[32], portable[32];
    orb_descriptor_detail::describe_avx2(centre, int(img.step), a, b, px.data(), py.data(), ours);
    orb_descriptor_detail::describe_portable(centre, int(img.step), a, b, px.data(), py.data(),
                                             portable);
    ASSERT_EQ(std::memcmp(ours, portable, 32), 0) << "trial " << trial;
  }
#else
  GTEST_SKIP() << "the AVX2 kernels are built for x86-64 only";
#endif
}

// The fused grey halving is cvtColor then a 2x2 INTER_AREA halving, bit for
// bit. Every one of the 2^24 colours: each fills a 2x2 block, so the halved
// pixel is that colour's grey alone.
TEST(GreyHalved, GreysEveryColourAsOpenCvDoes) {
  cv::Mat colours(256, 256, CV_8UC3), blocks, half, expected;
  for (int r = 0; r < 256; ++r) {
    for (int g = 0; g < 256; ++g)
      for (int b = 0; b < 256; ++b)
        colours.at<cv::Vec3b>(g, b) = cv::Vec3b(uchar(b), uchar(g), uchar(r));
    cv::resize(colours, blocks, cv::Size(512, 512), 0, 0, cv::INTER_NEAREST);
    grey_halved(blocks, half);
    cv::cvtColor(colours, expected, cv::COLOR_BGR2GRAY);
    ASSERT_EQ(cv::norm(half, expected, cv::NORM_INF), 0) << "red " << r;
  }
}

// And the 2x2 means on noise, at widths around the 32-pixel steps, odd sizes
// (the last row and column dropped) and views into a larger frame.
TEST(GreyHalved, IsOpenCvsGreyThenHalvingOnNoiseViewsAndOddSizes) {
  cv::RNG rng(5);
  cv::Mat frame(731, 1290, CV_8UC3);
  rng.fill(frame, cv::RNG::UNIFORM, 0, 256);
  for (const cv::Rect r :
       {cv::Rect(0, 0, 1290, 731), cv::Rect(0, 0, 1280, 720), cv::Rect(3, 1, 64, 2),
        cv::Rect(5, 7, 63, 33), cv::Rect(1, 2, 65, 5), cv::Rect(0, 0, 2, 2), cv::Rect(9, 4, 31, 3),
        cv::Rect(11, 13, 97, 41), cv::Rect(2, 0, 1287, 731)}) {
    const cv::Mat view = frame(r);
    cv::Mat half, grey, expected;
    grey_halved(view, half);
    cv::cvtColor(view(cv::Rect(0, 0, r.width & ~1, r.height & ~1)), grey, cv::COLOR_BGR2GRAY);
    cv::resize(grey, expected, cv::Size(r.width / 2, r.height / 2), 0, 0, cv::INTER_AREA);
    ASSERT_EQ(half.size(), expected.size()) << r;
    EXPECT_EQ(cv::norm(half, expected, cv::NORM_INF), 0) << r;
    cv::Mat by_opencv;
    grey_halved_by_opencv(view, by_opencv);
    EXPECT_EQ(cv::norm(by_opencv, expected, cv::NORM_INF), 0) << r;
  }
}

TEST(CameraMotion, FallsBackOnFeaturelessFrame) {
  const cv::Mat ref(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
  CameraMotion cm(CameraMotionParams{});
  cm.set_reference(ref, {});
  const MotionEstimate est = cm.estimate(ref.clone(), {});
  EXPECT_FALSE(est.applied);
  EXPECT_EQ(est.H, cv::Matx33d::eye()); // the last accepted H (none yet: identity) stands
}

TEST_P(CameraMotionOn, KeepsLastAcceptedHomographyWhenFitIsPoor) {
  const cv::Mat ref = first_frame();
  ASSERT_FALSE(ref.empty());
  const cv::Matx33d H(1, 0, 4, 0, 1, -2, 0, 0, 1);
  CameraMotion cm(CameraMotionParams{});
  cm.set_reference(ref, {});
  ASSERT_TRUE(cm.estimate(warp(ref, H), {}).applied);
  const MotionEstimate blank = cm.estimate(cv::Mat(ref.size(), CV_8UC3, cv::Scalar(0, 0, 0)), {});
  EXPECT_FALSE(blank.applied);
  EXPECT_LT(grid_displacement(blank.H, H, ref.size()), 0.5);
}

MT_FOOTAGE_SUITE(CameraMotionOn, "vot_book");

} // namespace
} // namespace motiontrack
