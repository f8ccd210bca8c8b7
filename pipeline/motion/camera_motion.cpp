#include "pipeline/motion/camera_motion.h"

#include <algorithm>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "pipeline/common/downscale.h"
#include "pipeline/motion/binary_match.h"
#include "pipeline/motion/grey_halve.h"
#include "pipeline/motion/homography_fit.h"
#include "pipeline/motion/shi_tomasi.h"

namespace motiontrack {

namespace {
constexpr int kFlowWindow = 11;
}

CameraMotion::CameraMotion(const CameraMotionParams& params)
    : params_(params),
      // Frames a few apart hardly change scale: one pyramid level by default
      // (orb_levels), not ORB's usual eight; two cost nearly twice as much.
      orb_(OrbParams{params.orb_features, params.orb_levels}) {}

cv::Mat CameraMotion::background_mask(cv::Size size, const std::vector<Box>& exclude) const {
  cv::Mat mask(size, CV_8U, cv::Scalar(255));
  for (const Box& b : exclude) {
    const double mx = b.w * params_.box_margin, my = b.h * params_.box_margin;
    const cv::Rect r(
        cv::Point(int((b.x - mx) * scale_), int((b.y - my) * scale_)),
        cv::Point(int((b.x + b.w + mx) * scale_) + 1, int((b.y + b.h + my) * scale_) + 1));
    mask(r & cv::Rect(cv::Point(), size)).setTo(0);
  }
  return mask;
}

void CameraMotion::prepare(const cv::Mat& bgr, const std::vector<Box>& exclude, bool features) {
  scale_ = std::min(1.0, double(params_.work_width) / bgr.cols);
  cv::Mat grey;
  if (params_.exact_area && scale_ < 1.0) {
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    cv::resize(grey, cur_grey_, cv::Size(), scale_, scale_, cv::INTER_AREA);
  } else if (scale_ <= 0.5 && bgr.cols >= 4 && bgr.rows >= 4) {
    // downscale's first halving, fused with the grey conversion: the same
    // pixels, one pass over the frame instead of three (grey_halve.h).
    grey_halved(bgr, grey);
    downscale(grey, cur_grey_, 2 * scale_);
  } else {
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    downscale(grey, cur_grey_, scale_);
  }
  cur_mask_ = background_mask(cur_grey_.size(), exclude);
  cur_keys_.clear();
  cur_desc_.release();
  cur_has_features_ = false;
  if (features)
    compute_features();
}

void CameraMotion::compute_features() {
  if (params_.use_features && !cur_has_features_)
    orb_.detect_and_compute(cur_grey_, cur_mask_, cur_keys_, cur_desc_);
  cur_has_features_ = true;
}

void CameraMotion::set_reference(const cv::Mat& bgr, const std::vector<Box>& exclude) {
  prepare(bgr, exclude, true);
  adopt_current_as_reference();
}

void CameraMotion::promote_current(const std::vector<Box>& exclude) {
  if (cur_grey_.empty())
    return;
  // ORB skipped on this frame (LK sufficed): the reference needs its own,
  // on the background as the frame's own targets left it.
  compute_features();
  cur_mask_ = background_mask(cur_grey_.size(), exclude);
  std::vector<cv::KeyPoint> keys;
  cv::Mat desc;
  for (size_t i = 0; i < cur_keys_.size(); ++i) {
    if (cur_mask_.at<uchar>(cv::Point(cur_keys_[i].pt)) == 0)
      continue;
    keys.push_back(cur_keys_[i]);
    desc.push_back(cur_desc_.row(int(i)));
  }
  cur_keys_ = std::move(keys);
  cur_desc_ = desc;
  adopt_current_as_reference();
}

void CameraMotion::adopt_current_as_reference() {
  ref_grey_ = cur_grey_.clone();
  ref_keys_ = cur_keys_;
  ref_desc_ = cur_desc_.clone();
  ref_corners_.clear();
  ref_pyramid_.clear();
  if (params_.use_flow) {
    cv::buildOpticalFlowPyramid(ref_grey_, ref_pyramid_, cv::Size(kFlowWindow, kFlowWindow),
                                params_.flow_levels - 1);
    find_corners();
  }
  H_work_ = cv::Matx33d::eye();
}

void CameraMotion::find_corners() {
  constexpr double kQuality = 0.01, kMinDistance = 8; // work-image pixels
  if (params_.corner_level <= 0) {
    shi_tomasi_.detect(ref_grey_, cur_mask_, params_.flow_corners, kQuality, kMinDistance,
                       ref_corners_);
    return;
  }
  // The level's image: the LK pyramid's own (image and derivatives
  // alternate in it), or halvings of the reference when the pyramid is
  // shallower. A coarse pixel is background only when all its fine pixels are.
  const int level = params_.corner_level;
  cv::Mat image;
  if (size_t(2 * level) < ref_pyramid_.size()) {
    image = ref_pyramid_[size_t(2 * level)];
  } else {
    image = ref_grey_;
    for (int l = 0; l < level; ++l)
      cv::pyrDown(image, image);
  }
  cv::Mat coverage, mask;
  cv::resize(cur_mask_, coverage, image.size(), 0, 0, cv::INTER_AREA);
  cv::compare(coverage, 255, mask, cv::CMP_EQ);
  const double up = double(1 << level);
  shi_tomasi_.detect(image, mask, params_.flow_corners, kQuality, kMinDistance / up, ref_corners_);
  for (cv::Point2f& p : ref_corners_) // pyrDown's pixel x is the finer level's 2x
    p *= float(up);
}

MotionEstimate CameraMotion::estimate(const cv::Mat& bgr, const std::vector<Box>& exclude) {
  return fit(correspond(bgr, exclude));
}

Correspondences CameraMotion::correspond(const cv::Mat& bgr, const std::vector<Box>& exclude) {
  Correspondences c;
  if (!has_reference()) {
    set_reference(bgr, exclude);
    c.is_reference = true;
    c.scale = scale_;
    return c;
  }
  const bool on_demand = params_.features_on_demand && params_.use_flow && !ref_corners_.empty();
  prepare(bgr, exclude, !on_demand);
  c.scale = scale_;

  // 1. Flow vectors: LK from the reference's corners, started where the last
  // accepted H puts them, so that motion accumulated over the slice does not
  // have to be found from scratch.
  std::vector<cv::Point2f> flow_src, flow_dst;
  if (params_.use_flow && !ref_corners_.empty()) {
    std::vector<cv::Point2f> guess;
    cv::perspectiveTransform(ref_corners_, guess, cv::Mat(H_work_));
    std::vector<uchar> ok;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(
        ref_pyramid_, cur_grey_, ref_corners_, guess, ok, err, cv::Size(kFlowWindow, kFlowWindow),
        params_.flow_levels - 1,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 10, 0.05),
        cv::OPTFLOW_USE_INITIAL_FLOW);
    const cv::Rect inside(cv::Point(), cur_grey_.size());
    for (size_t i = 0; i < ok.size(); ++i) {
      if (!ok[i] || !inside.contains(cv::Point(guess[i])))
        continue;
      if (cur_mask_.at<uchar>(cv::Point(guess[i])) == 0)
        continue; // landed on a target
      flow_src.push_back(ref_corners_[i]);
      flow_dst.push_back(guess[i]);
    }
  }

  // 2. Sparse feature matches, reference descriptors against this frame's:
  // on demand, only when the flow vectors alone do not fit.
  if (on_demand) {
    if (robust_fit(flow_src, flow_dst, c.flow_fit, c.flow_inliers)) {
      c.src = std::move(flow_src);
      c.dst = std::move(flow_dst);
      c.flow_vectors = int(c.src.size());
      return c;
    }
    c.flow_fit.release();
    c.flow_inliers.clear();
    compute_features();
  }
  if (params_.use_features && !ref_desc_.empty() && !cur_desc_.empty()) {
    for (const auto& [r, k] : ratio_matches(ref_desc_, cur_desc_, params_.match_ratio)) {
      c.src.push_back(ref_keys_[r].pt);
      c.dst.push_back(cur_keys_[k].pt);
    }
    c.feature_matches = int(c.src.size());
  }
  c.src.insert(c.src.end(), flow_src.begin(), flow_src.end());
  c.dst.insert(c.dst.end(), flow_dst.begin(), flow_dst.end());
  c.flow_vectors = int(flow_src.size());
  return c;
}

bool CameraMotion::robust_fit(const std::vector<cv::Point2f>& src,
                              const std::vector<cv::Point2f>& dst, cv::Mat& H,
                              std::vector<uchar>& inliers) const {
  const int n = int(src.size());
  if (n < params_.min_correspondences || n < 4)
    return false;
  H = cv::findHomography(src, dst, params_.lo_ransac ? cv::USAC_DEFAULT : cv::RHO,
                         params_.ransac_threshold, inliers, 2000, 0.995);
  const int good = cv::countNonZero(inliers);
  return !H.empty() && 1.0 - double(good) / n <= params_.max_outlier_ratio &&
         good >= params_.min_correspondences;
}

MotionEstimate CameraMotion::fit(const Correspondences& c) {
  MotionEstimate est;
  if (c.is_reference) {
    est.applied = true; // the frame is its own reference: H = I exactly
    return est;
  }
  const auto& src = c.src;
  const auto& dst = c.dst;
  est.feature_matches = c.feature_matches;
  est.flow_vectors = c.flow_vectors;
  const double scale = c.scale;

  // 3. A robust fit over both sets together (PROSAC-based RHO: the same
  // robust fit as RANSAC at a tenth of its time when half the vectors are
  // outliers; or LO-RANSAC); a poor fit is not applied. The flow stage may
  // have fitted already.
  const int n = int(src.size());
  std::vector<uchar> inlier = c.flow_inliers;
  cv::Mat Hm = c.flow_fit;
  const bool accepted = !Hm.empty() || robust_fit(src, dst, Hm, inlier);
  if (!inlier.empty())
    est.inliers = cv::countNonZero(inlier);
  if (accepted) {
    // Final least-squares fit on the inlying flow vectors alone when there
    // are enough: LK is sub-pixel, while ORB keypoints sit on the integer
    // grid of a downscaled pyramid level. ORB's part is robustness (large
    // jumps, where LK's start is far off), not precision.
    std::vector<cv::Point2f> fs, fd;
    for (int i = est.feature_matches; i < n; ++i)
      if (inlier[i])
        fs.push_back(src[i]), fd.push_back(dst[i]);
    H_work_ = cv::Matx33d(Hm);
    const size_t enough = size_t(std::max(8, params_.min_correspondences / 2));
    cv::Matx33d refined;
    if (fs.size() >= enough && fit_homography_least_squares(fs, fd, refined)) {
      H_work_ = refined;
      // The consensus again, by the refit: RHO's inliers are those of its
      // best 4-point sample, whose noise can leave true background vectors
      // near the frame's edges outside the threshold. Which fits are applied
      // does not change (that stays RHO's outlier test); only H's precision.
      const double t2 = params_.ransac_threshold * params_.ransac_threshold;
      for (int round = 0; round < params_.refit_rounds; ++round) {
        std::vector<cv::Point2f> rs, rd;
        for (int i = est.feature_matches; i < n; ++i) {
          const cv::Point2d e = map_point(H_work_, src[i]) - cv::Point2d(dst[i]);
          if (e.dot(e) <= t2)
            rs.push_back(src[i]), rd.push_back(dst[i]);
        }
        if (rs == fs || rs.size() < enough || !fit_homography_least_squares(rs, rd, refined))
          break;
        H_work_ = refined;
        fs = std::move(rs), fd = std::move(rd);
      }
    }
    est.applied = true;
    if (params_.static_ratio > 0) {
      int still = 0;
      for (int i = 0; i < n; ++i)
        still += cv::norm(dst[i] - src[i]) <= params_.ransac_threshold;
      if (still >= params_.static_ratio * est.inliers) {
        H_work_ = cv::Matx33d::eye();
        est.static_camera = true;
      }
    }
  }
  // H_full = S⁻¹ H_work S, S = diag(s, s, 1) taking frame to work pixels.
  const cv::Matx33d S(scale, 0, 0, 0, scale, 0, 0, 0, 1);
  const cv::Matx33d Si(1 / scale, 0, 0, 0, 1 / scale, 0, 0, 0, 1);
  est.H = Si * H_work_ * S;
  return est;
}

} // namespace motiontrack
