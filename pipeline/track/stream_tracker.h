// The paper's per-target tracker, run for every target of one stream.
//
// Per frame: (1) camera motion, once for the stream: H from the slice's
// reference frame to this frame, all targets' boxes excluded from the
// background; (2) per target, the Kalman prediction in reference
// coordinates, projected into the frame by H, and the adaptive search
// region around it; (3) the detector on that region; (4) a Kalman update
// when the detector's confidence exceeds θd, otherwise coasting on the
// prediction; (5) every n frames the reference is handed over to the
// current frame and each target's state is mapped into it.
//
// MD (decoupling), MP (motion prediction) and ASR (adaptive region) switch
// off one by one; with all three off this is the plain detector searching
// around the last position (upstream NanoTrack): the baseline.
//
// This is the one tracking loop of the project: the evaluator runs it
// through process(), and the live pipeline runs the same steps
// (begin_frame / plan_frame / finish / end_frame), each on the stage thread
// that owns it, with detection spread over a worker pool. The camera-motion
// half (the slice schedule and the background's excluded boxes) is
// StreamMotion's, run here by process() and in the live pipeline by its flow
// and homography stages. The track lifecycle (tracking → coasting → lost →
// removed) is here too: end_frame() removes the tracks that were published
// as lost on that frame.
//
// Threading: one thread at a time per StreamTracker (the stream's stage
// threads hand it along); plan() and finish() of different targets may not
// run concurrently either, but detect() on the requests plan() returns may.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/detect/detector.h"
#include "pipeline/detect/search_region.h"
#include "pipeline/motion/camera_motion.h"
#include "pipeline/motion/stream_motion.h"
#include "pipeline/track/kalman_filter.h"

namespace motiontrack {

struct TrackerParams {
  bool decouple = true;        // MD
  bool predict = true;         // MP
  bool adaptive_region = true; // ASR
  int reference_interval = 3;  // n: frames per slice
  double theta_d = 0.35;       // θd: update only above this confidence
  // ASR's window half-width is at least this many standard deviations of
  // the predicted centre, so the region follows the prediction's uncertainty.
  // 0 (the paper's S from the speed alone) by cross-validation over clips:
  // 3 made no difference held out.
  double region_sigmas = 0.0;
  // ASR's window is never narrower than this fraction of the detector's
  // standard one (0: the paper's k down to 1, half the standard width).
  double min_window_scale = 0.0;
  // ASR may widen the crop itself (up to this factor of the standard crop)
  // when the region outgrows the detector's standard crop; 1 = never.
  double max_crop_growth = 1.0;
  // Mix the Kalman prediction with two simpler hypotheses: "the target
  // stays where it was in the image" (a camera that follows its target) and,
  // with MD, "it stays where it was in the world" (the last output moved by
  // the camera motion alone). Each is weighted by the inverse of its recent
  // squared error against the detections, so each target leans on whichever
  // has been predicting it best (an IMM-like model choice). false: the
  // Kalman prediction alone.
  bool mix_static = true;
  double mix_memory = 0.3; // weight of the newest error in the running mean
  // Each hypothesis weighs 1 / error^mix_power: 1 is inverse-variance
  // weighting, larger values lean harder on the best one (→ winner takes all).
  double mix_power = 1.0; // 3 is no gain held out at the shipped values (BENCHMARKS.md)
  // Where the detector's size prior comes from: the Kalman state carried
  // through H (true), or the last output's size in the image (false), so
  // that the size is smoothed once, by the detector, and a homography that
  // fits the background's depth rather than the target's cannot rescale it.
  bool predict_size = false;
  // With MP: predict the size as well as the position. An alpha-beta
  // filter on the log of the target's side, fed by the detector's raw
  // (unsmoothed) boxes, gives the side and its growth rate; the size prior
  // is the side it predicts for this frame (aspect from the last output).
  // The detector smooths its size towards that prior (upstream NanoTrack's
  // lr·penalty·score), and anchored on the last size alone that smoothing
  // lags a fast-growing target for good. The raw boxes, not the outputs,
  // feed it: an output is already pulled towards the prior, and a rate
  // learnt from outputs would feed on itself.
  // Off by default: measured, it wins on fast-growing targets and loses on
  // the rest, pedestrians of a crowd most (BENCHMARKS.md).
  bool predict_scale = false;
  double scale_alpha = 0.5; // side gain
  double scale_beta = 0.1;  // growth-rate gain
  double max_growth = 0.3;  // |rate| bound, log side per frame interval
  // With MP: tell the detector where the stream's other targets are
  // predicted, so that it does not take one of them (a look-alike, or an
  // occluder passing in front) for this one; the target coasts instead.
  // Off (upstream) by default: one crowd clip cannot cross-validate it; on
  // it halves id swaps there and costs failures and accuracy (BENCHMARKS.md).
  bool avoid_other_targets = false;
  // A floor under the motion model: where the search it plans lies more than
  // second_search_gap target sides from the last output, the plain
  // detector's own search (around the last output) runs as well, and its
  // answer replaces the planned search's where it found another object
  // (overlap below second_search_overlap) with a higher score
  // (SearchRequest::extras). A prediction that has gone astray then cannot
  // hide the target from the detector: the Siamese detector's bias to the
  // centre of its crop would otherwise confirm the wrong prediction. An
  // answer found by any extra search restarts the motion model there
  // (velocity 0), as a new target's: the model that missed it was wrong.
  // Off by default: cross-validated over the developer set it was no gain
  // in tracking (within noise) and cost the prediction outside noise
  // (each win restarts the motion model), at a second detection where it
  // runs (BENCHMARKS.md).
  bool second_search = false;
  double second_search_gap = 0.25;
  // The search moves with the prediction only where the prediction moves it
  // by more than this many target sides; below, it stays at the last output,
  // as the plain detector's does. The detector finds the target there
  // anyway, and a search that follows every small wobble of the prediction
  // feeds the detector's bias to the centre of its crop back into the
  // filter: run again with the first box moved by a hundredth of a pixel,
  // such a tracker ends elsewhere (BENCHMARKS.md, the whole developer set).
  // 0: the paper's, the search always at the
  // prediction. The prediction itself (TargetResult::predicted, the motion
  // figures) is the same either way.
  double predict_min_shift = 0.25;
  double second_search_overlap = 0.5;
  // Lost and found: while a target coasts, a wider search around its last
  // output (the standard crop grown by lost_crop_growth) runs beside the
  // prediction's, and after lost_scan_after frames of coasting the whole
  // frame is scanned too, lost_scan_tiles standard crops a frame in turn.
  // Their answers are taken only above reacquire_score (and above the
  // prediction's), so a target that left the frame is not replaced by a
  // look-alike of middling score.
  bool lost_and_found = true;
  double lost_crop_growth = 2.0;
  double lost_scan_after = 5;
  int lost_scan_tiles = 2;
  double reacquire_score = 0.8;
  // Output the Kalman posterior (true) or the detection itself (false).
  bool output_posterior = false;
  // Frames (nominal intervals) of coasting after which a track is lost.
  double lost_after = 50;
  // Two tracks on one object: where two targets' outputs overlap by at least
  // merge_overlap for merge_after frames (nominal intervals) running, the
  // younger one (the larger id) is lost on the next frame, so that one object
  // does not carry two ids for good; the older keeps its id. With MP only,
  // as lost-and-found: the baseline stays upstream NanoTrack. 0: never.
  double merge_overlap = 0.8;
  double merge_after = 10;
  SearchRegionParams region;
  KalmanParams kalman;
  CameraMotionParams motion;

  // The ablation rows of the paper, by name: baseline, asr, md+asr, mp,
  // md+mp, full (also md). Throws std::invalid_argument on an unknown name.
  static TrackerParams variant(const std::string& name, const TrackerParams& base);
  static TrackerParams variant(const std::string& name);
};

enum class TrackState { Tracking, Coasting, Lost, Removed };
const char* to_string(TrackState s);

// One target's result for one frame, all in the frame's pixel coordinates.
struct TargetResult {
  int id = 0;
  Box box; // the output
  double confidence = 0;
  TrackState state = TrackState::Tracking;
  bool updated = false; // the Kalman filter took this frame's detection
  Box predicted;        // where the motion model put the target before detection
  cv::Point2d velocity; // Kalman velocity, frame px per nominal frame interval
  SearchRequest search; // what the detector was asked
  int from_extra =
      -1; // which extra search gave the output (SearchRequest::extras); -1: the planned one
  double search_side = 0; // the ASR side S (frame px)
  // After this frame's update: the motion model's box one frame interval
  // ahead and the side of the region it would search there (this frame's
  // coordinates: the camera's next motion is not known yet), and the
  // diagonal of the state covariance (cx, cy, w, h, vx, vy; px², px²/frame²).
  Box next_predicted;
  double next_search_side = 0;
  std::array<double, 6> covariance{};
};

struct FrameResult {
  MotionEstimate motion;
  std::vector<TargetResult> targets;
  std::vector<int> removed; // lost on this frame (published once as lost), now gone
};

class StreamTracker {
public:
  // Camera motion is estimated inside (Internal: process(), begin_frame(bgr,
  // time)), or by the caller's stages with their own StreamMotion and handed
  // in (External: begin_frame(bgr, time, estimate)).
  enum class Motion { Internal, External };
  StreamTracker(const TrackerParams& params, std::shared_ptr<Detector> detector,
                Motion motion = Motion::Internal);

  // Adds a target on the frame last processed and returns its id; it is
  // tracked from the next frame on. Before any frame is processed, `bgr`
  // becomes the stream's first frame (and, Internal, its first reference,
  // with the box kept out of its background). Ids are never reused. A
  // given id (> 0: a standby taking over keeps the primary's ids) must not
  // be in use; later ids continue after it.
  int add_target(const cv::Mat& bgr, const Box& box, double time, int id = 0);
  bool remove_target(int id);
  // Removes the target and hands its appearance model to the caller (for
  // finding it again later); nullptr when the id is unknown.
  std::unique_ptr<TargetTemplate> release_target(int id);
  // A second measurement of a target on the frame last finished (`box`, in
  // its pixels): another detector's box (an object detector's, which
  // confirmed the target) updates its filter and becomes its last output,
  // so that the next frame's search starts from both. False when the id is
  // unknown or the box does not map to the reference.
  bool correct_target(int id, const Box& box);
  std::vector<int> target_ids() const;
  // Every target's last output in the frame last processed: what the next
  // frames' backgrounds exclude (StreamMotion::record).
  std::vector<Box> target_boxes() const;
  // Internal: the targets that will be added on the first frame, so that
  // the first frames' backgrounds exclude them, as the live pipeline does
  // for a stream's configured targets.
  void set_initial_targets(std::vector<Box> boxes);

  // All steps for one frame; `time` in nominal frame intervals. Every
  // target is planned before any is detected, so that each search knows
  // where the others are predicted.
  FrameResult process(const cv::Mat& bgr, double time);

  // The same, step by step.
  MotionEstimate begin_frame(const cv::Mat& bgr, double time);
  // With Motion::External: `est` is H from the stream's reference to `bgr`.
  void begin_frame(const cv::Mat& bgr, double time, const MotionEstimate& est);
  // Plans every target's search (plan()), then shares the predictions
  // (share_predictions()); the requests in id order.
  std::vector<std::pair<int, SearchRequest>> plan_frame();
  SearchRequest plan(int id);
  // Adds the other targets' predictions (from plan()) to each request, when
  // avoid_other_targets is on; call after plan() for every target.
  void share_predictions(std::map<int, SearchRequest>& requests) const;
  TargetResult finish(int id, const Detection& detection);
  // The slice hand-over when due, and the lifecycle's last step: the
  // targets lost on this frame are removed; returns their ids.
  std::vector<int> end_frame();

  const TargetTemplate& target_template(int id) const;
  const DetectorFrame& detector_frame() const { return frame_; }
  const TrackerParams& params() const { return params_; }
  Detector& detector() { return *detector_; }

private:
  struct Target {
    std::unique_ptr<TargetTemplate> tmpl;
    KalmanFilter kf;
    Box last_ref; // last output, reference coordinates
    double last_time = 0;
    double coast_since = -1;
    TrackState state = TrackState::Tracking;
    TargetResult pending; // filled by plan(), completed by finish()
    Box last_frame_box;   // last output, in the coordinates of the frame it came from
    // The hypotheses of this frame (Kalman, still in the image, still in the
    // world) and their running mean squared errors (÷ target area).
    std::array<cv::Point2d, 3> hypotheses;
    std::array<double, 3> errors{1, 1, 1};
    int hypothesis_count = 0;
    int scan_next = 0; // lost and found: the next tile of the frame to scan
    // Two tracks on one object: since when each older target's output has
    // overlapped this one's, and whether this one is to be lost as a duplicate.
    std::map<int, double> overlap_since;
    bool duplicate = false;
    double log_side = 0; // predict_scale: filtered log side
    double growth = 0;   // and its rate, per frame interval
  };

  void hand_over();
  // Marks the younger of two targets whose outputs have coincided for
  // merge_after frames (TrackerParams::merge_overlap).
  void mark_duplicates();
  // The paper's prediction, in three parts. The mixing: the Kalman prior's
  // centre mixed with "still in the image" and "still in the world", each
  // weighted by 1/error^mix_power of its recent errors.
  Box mixed_prior(Target& t, const Box& prior) const;
  // The size prior: the last output's size, or (predict_scale) the side the
  // scale filter predicts `dt` on, with the last output's aspect.
  Box size_prior(const Target& t, const Box& prior, double dt) const;
  // The adaptive search region (ASR): the crop and window from the speed the
  // prior moves at in the frame (v, px per frame interval; J carries the
  // reference's covariance into the frame); the standard crop without ASR.
  void plan_region(const Target& t, const cv::Matx22d& J, const cv::Vec2d& v, double dt,
                   TargetResult& r) const;
  // Where the search goes: the prior's centre, or the last output's where
  // the prior moves it by no more than predict_min_shift target sides.
  cv::Point2d search_centre(const Target& t, const Box& prior) const;
  // Adds the plain detector's search to `q` where q strays from the last output.
  void plan_second_search(const Target& t, SearchRequest& q) const;
  // Adds a coasting target's wider search and its share of the frame scan.
  void plan_lost_search(Target& t, SearchRequest& q);
  void start_frame(const cv::Mat& bgr, double time, const MotionEstimate& est);
  Box to_frame(const Box& ref_box) const { return map_box(H_, ref_box); }
  Box to_reference(const Box& frame_box) const { return map_box(H_inv_, frame_box); }

  TrackerParams params_;
  std::shared_ptr<Detector> detector_;
  Motion motion_source_;
  StreamMotion motion_;           // Internal only
  int64_t frames_ = 0;            // Internal: frames whose motion has been estimated
  bool handover_pending_ = false; // est.reference_after of this frame
  std::map<int, Target> targets_;
  int next_id_ = 1;

  DetectorFrame frame_;
  double time_ = 0;
  cv::Matx33d H_ = cv::Matx33d::eye(), H_inv_ = cv::Matx33d::eye();
};

} // namespace motiontrack
