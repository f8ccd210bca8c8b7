// Camera-motion decoupling: the homography H from the current reference
// frame to the current frame, estimated from two kinds of background
// correspondences combined, as the paper does: ORB feature matches
// (reference descriptors against the current frame's) and pyramidal
// Lucas-Kanade flow vectors of the reference's corners; the final fit is
// refined on the sub-pixel flow inliers, and again on the flow vectors the
// refit explains (refit_rounds). Target boxes, grown
// by a margin, are excluded from both; RANSAC fits H on a downscaled grey
// image and H is rescaled to full resolution. When correspondences are too
// few or RANSAC rejects too many of them, decoupling is not applied to the
// frame and the last accepted H stands.
//
// Cost: the grey frame is downscaled by halvings and a bilinear step
// (pipeline/common/downscale.h), not OpenCV's one-step INTER_AREA, which costs many
// times more at a non-integer factor. ORB on demand (features_on_demand: only
// on frames LK alone cannot fit) is cheaper but off: it raised the failures on
// the developer clips, ORB's matches also being what refuses a doubtful fit.
// ORB runs on one pyramid level; the least-squares refit
// (pipeline/motion/homography_fit.h), the reference's corners (pipeline/motion/shi_tomasi.h),
// the grey conversion with the first halving (pipeline/motion/grey_halve.h) and ORB's
// keypoints and descriptors (pipeline/motion/orb_features.h) are our own code, each
// giving OpenCV's results exactly at a fraction of its cost (BENCHMARKS.md,
// "XNNPACK detector", has every figure).
//
// One instance per stream; called by one thread at a time. Not thread-safe
// (it keeps the reference's features and the current frame's scratch).
#pragma once

#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "pipeline/common/geometry.h"
#include "pipeline/motion/orb_features.h"
#include "pipeline/motion/shi_tomasi.h"

namespace motiontrack {

struct CameraMotionParams {
  // Frames are downscaled to this width (never up). 160 px is cheaper with the tracking
  // within noise, but the published H twice as imprecise on known warps (BENCHMARKS.md).
  int work_width = 256;
  bool use_features = true; // ORB matches
  bool use_flow = true;     // LK flow vectors
  int orb_features = 100;   // ORB keypoints per frame
  // ORB pyramid levels. One: two cost nearly twice as much, frames a few apart hardly change
  // scale, and the tracking stayed within noise (BENCHMARKS.md).
  int orb_levels = 1;
  double match_ratio = 0.8; // Lowe ratio test on Hamming distances
  int flow_corners = 100;   // Shi-Tomasi corners of the reference for LK
  int flow_levels = 3;      // LK pyramid levels
  // The pyramid level of the reference whose Shi-Tomasi corners LK follows: 0, the work image;
  // 1, its half (a quarter of the pixels: the corners cost a quarter as much), the corners
  // scaled back to the work image, where LK follows them at full precision.
  int corner_level = 0;
  double ransac_threshold = 1.5; // reprojection error, work-image pixels
  // The robust fit: false, RHO (PROSAC); true, OpenCV's USAC (LO-RANSAC: each new best model
  // is re-fitted on its inliers). LO-RANSAC is the more precise on known warps and cheaper,
  // but its larger consensus lets more doubtful fits pass max_outlier_ratio (chosen under RHO)
  // and raised the failures (BENCHMARKS.md).
  bool lo_ransac = false;
  // After the least-squares refit on RHO's flow inliers: this many rounds of taking the flow
  // vectors within ransac_threshold of the refit as the inliers and fitting again (until the
  // set stops changing). Precision only: which fits are applied is RHO's decision either way.
  // One round: on known warps it cut the error's 90th percentile and its worst case by nearly
  // half, the tracking within noise (BENCHMARKS.md).
  int refit_rounds = 1;
  int min_correspondences = 16; // fewer: decoupling not applied
  // More rejected by RANSAC: not applied. 0.5 by cross-validation over
  // clips: 0.8 wins in sample (vot_car1) and loses on held-out clips.
  double max_outlier_ratio = 0.5;
  double box_margin = 0.3; // target boxes grow by this fraction per side
  // Model choice: when the identity (a camera that has not moved since the
  // reference) explains this fraction of H's inliers, H = I exactly, so a
  // static camera adds no fitting noise. 0: never.
  // 0 by cross-validation over clips: 0.9 made no difference held out.
  double static_ratio = 0.0;
  // true: ORB only when LK's vectors alone would not give an accepted fit
  // (and for a new reference). false: every frame, as the paper describes
  // it. false by replicated evaluation: true raised the failures.
  bool features_on_demand = false;
  // The downscale: false, 2x2 halvings then bilinear; true, one INTER_AREA
  // resize (the slower form of the same low-pass; kept to measure against).
  bool exact_area = false;
};

struct MotionEstimate {
  cv::Matx33d H = cv::Matx33d::eye(); // reference → current frame, full resolution
  bool applied = false;               // this frame's own fit was accepted
  bool static_camera = false;         // the identity explained the correspondences
  int feature_matches = 0;
  int flow_vectors = 0;
  int inliers = 0;
  // Set by a stage pipeline's homography stage: this frame becomes the
  // reference of the frames after it (the slice hand-over), so the tracker
  // maps its states into it at the end of the frame.
  bool reference_after = false;
};

// The background correspondences of one frame against the reference, in
// work-image pixels: the output of the optical-flow stage and the input of
// the homography stage. The first `feature_matches` pairs are ORB matches,
// the rest LK flow vectors.
struct Correspondences {
  std::vector<cv::Point2f> src, dst; // reference → current frame
  int feature_matches = 0;
  int flow_vectors = 0;
  double scale = 1.0;        // work pixels per frame pixel
  bool is_reference = false; // the frame became the reference (first frame)
  // With features_on_demand, the flow stage already fitted the LK vectors
  // alone (to know whether ORB was needed): that RANSAC's result, which
  // fit() uses instead of repeating it. Empty otherwise.
  cv::Mat flow_fit;
  std::vector<uchar> flow_inliers;
};

class CameraMotion {
public:
  explicit CameraMotion(const CameraMotionParams& params);

  bool has_reference() const { return !ref_grey_.empty(); }
  // The reference's corners that LK follows, in work-image pixels.
  const std::vector<cv::Point2f>& reference_corners() const { return ref_corners_; }
  // Work-image pixels per frame pixel (of the last frame seen).
  double work_scale() const { return scale_; }
  // Makes `bgr` the reference.
  void set_reference(const cv::Mat& bgr, const std::vector<Box>& exclude);
  // Makes the frame last passed to estimate() the reference, reusing its ORB
  // features (minus those on the targets' new boxes): the slice hand-over.
  void promote_current(const std::vector<Box>& exclude);
  // H from the reference to `bgr`; `exclude` are the targets' boxes in `bgr`.
  // The same as fit(correspond(bgr, exclude)).
  MotionEstimate estimate(const cv::Mat& bgr, const std::vector<Box>& exclude);

  // The two halves of estimate(), for a stage pipeline: correspond() is the
  // optical-flow stage (grey pyramid, ORB matches, LK vectors; the costly
  // part), fit() the homography stage (RHO and the refit). fit() must see
  // the correspondences of each frame in order, before correspond() is
  // called on the next frame: LK starts from the last accepted H.
  Correspondences correspond(const cv::Mat& bgr, const std::vector<Box>& exclude);
  MotionEstimate fit(const Correspondences& c);

private:
  // Grey, downscaled, background mask; the ORB features too when `features`.
  void prepare(const cv::Mat& bgr, const std::vector<Box>& exclude, bool features);
  void compute_features();
  // RHO on the pairs; true when the fit passes the acceptance rules.
  bool robust_fit(const std::vector<cv::Point2f>& src, const std::vector<cv::Point2f>& dst,
                  cv::Mat& H, std::vector<uchar>& inliers) const;
  void adopt_current_as_reference();
  // The reference's corners for LK (after its pyramid is built).
  void find_corners();
  cv::Mat background_mask(cv::Size size, const std::vector<Box>& exclude) const;

  CameraMotionParams params_;
  double scale_ = 1.0; // work pixels per frame pixel
  OrbFeatures orb_;

  // The reference (work resolution).
  cv::Mat ref_grey_;
  std::vector<cv::Mat> ref_pyramid_;
  std::vector<cv::KeyPoint> ref_keys_;
  cv::Mat ref_desc_;
  std::vector<cv::Point2f> ref_corners_;
  ShiTomasiCorners shi_tomasi_;             // finds them (OpenCV's corners, its buffers kept)
  cv::Matx33d H_work_ = cv::Matx33d::eye(); // last accepted, work resolution

  // The frame last passed to estimate() (or set_reference()).
  cv::Mat cur_grey_, cur_mask_;
  bool cur_has_features_ = false;
  std::vector<cv::KeyPoint> cur_keys_;
  cv::Mat cur_desc_;
};

} // namespace motiontrack
