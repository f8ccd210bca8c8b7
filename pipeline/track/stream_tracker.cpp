#include "pipeline/track/stream_tracker.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pipeline/common/geometry.h"

namespace motiontrack {

namespace {
// Frame times are in nominal intervals, and a live source's are media
// seconds × fps: 31 frames in may read 30.999999999999996. A duration
// compared with a count of frames allows for that, so that the evaluator's
// integer times and the live path's agree on which frame a rule fires.
constexpr double kFrameSlack = 1e-6;

bool at_least(double frames, double count) {
  return frames >= count - kFrameSlack;
}

bool finite(const Box& b) {
  return std::isfinite(b.x) && std::isfinite(b.y) && std::isfinite(b.w) && std::isfinite(b.h);
}
} // namespace

TrackerParams TrackerParams::variant(const std::string& name, const TrackerParams& base) {
  TrackerParams p = base;
  const auto set = [&](bool md, bool mp, bool asr) {
    p.decouple = md, p.predict = mp, p.adaptive_region = asr;
  };
  if (name == "baseline")
    set(false, false, false);
  else if (name == "asr")
    set(false, false, true);
  else if (name == "md")
    set(true, false, false);
  else if (name == "md+asr")
    set(true, false, true);
  else if (name == "mp")
    set(false, true, false);
  else if (name == "md+mp")
    set(true, true, false);
  else if (name == "mp+asr")
    set(false, true, true);
  else if (name == "full")
    set(true, true, true);
  else
    throw std::invalid_argument("unknown variant '" + name +
                                "' (expected baseline, asr, md, md+asr, mp, md+mp, mp+asr, full)");
  return p;
}

TrackerParams TrackerParams::variant(const std::string& name) {
  return variant(name, TrackerParams{});
}

const char* to_string(TrackState s) {
  switch (s) {
  case TrackState::Tracking:
    return "tracking";
  case TrackState::Coasting:
    return "coasting";
  case TrackState::Lost:
    return "lost";
  case TrackState::Removed:
    return "removed";
  }
  return "?";
}

StreamTracker::StreamTracker(const TrackerParams& params, std::shared_ptr<Detector> detector,
                             Motion motion)
    : params_(params), detector_(std::move(detector)), motion_source_(motion),
      motion_(params.motion, params.decouple, params.reference_interval) {
  if (!detector_)
    throw std::invalid_argument("StreamTracker needs a detector");
}

int StreamTracker::add_target(const cv::Mat& bgr, const Box& box, double time, int given_id) {
  if (!box.valid())
    throw std::invalid_argument("target box must have w > 0 and h > 0");
  if (given_id < 0 || targets_.count(given_id))
    throw std::invalid_argument("target id " + std::to_string(given_id) + " is in use");
  if (frame_.bgr.data != bgr.data) {
    // Not the frame last processed: only before the first frame, which it
    // then becomes (Internal: the first reference, this box excluded).
    if (motion_source_ == Motion::Internal && frames_ == 0) {
      auto initial = motion_.initial_targets();
      initial.push_back(box);
      motion_.set_initial_targets(initial);
      begin_frame(bgr, time);
      end_frame();
    } else {
      frame_ = DetectorFrame::from(bgr);
      time_ = time;
    }
  }
  Target t;
  t.tmpl = detector_->make_template(frame_, box);
  t.last_ref = to_reference(box);
  t.kf = KalmanFilter(params_.kalman, t.last_ref);
  t.last_time = time;
  t.last_frame_box = box;
  t.log_side = 0.5 * std::log(box.area());
  const int id = given_id > 0 ? given_id : next_id_;
  next_id_ = std::max(next_id_, id + 1);
  targets_.emplace(id, std::move(t));
  return id;
}

bool StreamTracker::remove_target(int id) {
  return targets_.erase(id) > 0;
}

std::unique_ptr<TargetTemplate> StreamTracker::release_target(int id) {
  const auto it = targets_.find(id);
  if (it == targets_.end())
    return nullptr;
  std::unique_ptr<TargetTemplate> tmpl = std::move(it->second.tmpl);
  targets_.erase(it);
  return tmpl;
}

bool StreamTracker::correct_target(int id, const Box& box) {
  const auto it = targets_.find(id);
  if (it == targets_.end() || !box.valid())
    return false;
  Target& t = it->second;
  const Box measured = to_reference(box);
  if (!finite(measured))
    return false;
  t.kf.update(measured);
  const Box out = to_frame(t.kf.box());
  if (!finite(out))
    return false;
  t.last_ref = t.kf.box();
  t.last_frame_box = out;
  return true;
}

std::vector<int> StreamTracker::target_ids() const {
  std::vector<int> ids;
  for (const auto& [id, t] : targets_)
    ids.push_back(id);
  return ids;
}

std::vector<Box> StreamTracker::target_boxes() const {
  std::vector<Box> boxes;
  for (const auto& [id, t] : targets_)
    boxes.push_back(t.last_frame_box);
  return boxes;
}

void StreamTracker::set_initial_targets(std::vector<Box> boxes) {
  motion_.set_initial_targets(std::move(boxes));
}

const TargetTemplate& StreamTracker::target_template(int id) const {
  return *targets_.at(id).tmpl;
}

MotionEstimate StreamTracker::begin_frame(const cv::Mat& bgr, double time) {
  if (motion_source_ != Motion::Internal)
    throw std::logic_error("begin_frame without an estimate needs Motion::Internal");
  // What the live pipeline's flow and homography stages do for frame k,
  // with the same boxes: those after frame k−2 (StreamMotion's rule).
  const int64_t k = frames_++;
  if (k >= 1)
    motion_.record(k - 1, target_boxes());
  const std::vector<Box>& exclude = motion_.exclusion(k);
  const MotionEstimate est = motion_.fit(motion_.correspond(bgr, exclude), exclude);
  start_frame(bgr, time, est);
  return est;
}

void StreamTracker::begin_frame(const cv::Mat& bgr, double time, const MotionEstimate& est) {
  if (motion_source_ != Motion::External)
    throw std::logic_error("begin_frame with an estimate needs Motion::External");
  start_frame(bgr, time, est);
}

void StreamTracker::start_frame(const cv::Mat& bgr, double time, const MotionEstimate& est) {
  frame_ = DetectorFrame::from(bgr);
  time_ = time;
  if (params_.decouple) {
    H_ = est.H;
    H_inv_ = H_.inv();
  }
  handover_pending_ = est.reference_after;
}

std::vector<std::pair<int, SearchRequest>> StreamTracker::plan_frame() {
  std::map<int, SearchRequest> requests;
  for (auto& [id, t] : targets_)
    requests[id] = plan(id);
  share_predictions(requests);
  std::vector<std::pair<int, SearchRequest>> out;
  for (auto& [id, q] : requests) {
    targets_.at(id).pending.search = q;
    out.emplace_back(id, std::move(q));
  }
  return out;
}

SearchRequest StreamTracker::plan(int id) {
  Target& t = targets_.at(id);
  const double dt = std::max(1e-3, time_ - t.last_time);
  t.kf.predict(dt); // always run: ASR needs the velocity even without MP
  TargetResult& r = t.pending;
  r = TargetResult{};
  r.id = id;

  // Where to look: the prediction (MP) or the last output, in this frame.
  const Box prior_ref = params_.predict ? t.kf.box() : t.last_ref;
  Box prior = to_frame(prior_ref);
  if (params_.predict && params_.mix_static)
    prior = mixed_prior(t, prior);
  // Whatever went wrong upstream, the search never goes to a non-finite place.
  if (!finite(prior))
    prior = t.last_frame_box;
  if (!params_.predict_size)
    prior = size_prior(t, prior, dt);
  r.predicted = prior;
  const cv::Matx22d J = jacobian_at(H_, t.kf.box().centre());
  const cv::Vec2d v = J * cv::Vec2d(t.kf.velocity().x, t.kf.velocity().y);
  r.velocity = {v[0], v[1]};

  SearchRequest& q = r.search;
  q.centre = q.window_centre = search_centre(t, prior);
  q.prior = {prior.w, prior.h};
  plan_region(t, J, v, dt, r);
  plan_second_search(t, q);
  plan_lost_search(t, q);
  return q;
}

Box StreamTracker::mixed_prior(Target& t, const Box& prior) const {
  t.hypotheses[0] = prior.centre();
  t.hypotheses[1] = t.last_frame_box.centre();
  t.hypotheses[2] = to_frame(t.last_ref).centre();
  // Without camera motion (MD off, or a still camera) "still in the world"
  // is "still in the image": count it once, not twice.
  const cv::Point2d gap = t.hypotheses[2] - t.hypotheses[1];
  t.hypothesis_count = params_.decouple && gap.dot(gap) > 0.25 ? 3 : 2;
  // A hypothesis that is not finite (a homography that sends the point to
  // infinity) and its error are forgotten, not mixed: 0·∞ would poison
  // the prediction.
  for (int i = 0; i < t.hypothesis_count; ++i)
    if (!std::isfinite(t.hypotheses[i].x) || !std::isfinite(t.hypotheses[i].y) ||
        !std::isfinite(t.errors[i]))
      t.hypotheses[i] = t.hypotheses[1], t.errors[i] = 1;
  cv::Point2d c(0, 0);
  double total = 0;
  // Relative to the best hypothesis, so a large power cannot underflow.
  const double best = *std::min_element(t.errors.begin(), t.errors.begin() + t.hypothesis_count);
  for (int i = 0; i < t.hypothesis_count; ++i) {
    const double w = std::pow(best / t.errors[i], params_.mix_power);
    c += t.hypotheses[i] * w;
    total += w;
  }
  c *= 1 / total;
  return Box::from_centre(c.x, c.y, prior.w, prior.h);
}

Box StreamTracker::size_prior(const Target& t, const Box& prior, double dt) const {
  double g = 1.0;
  if (params_.predict && params_.predict_scale) {
    const double side = std::sqrt(t.last_frame_box.area());
    g = std::exp(t.log_side + t.growth * dt) / side;
    // Never more than a factor 2 from the last output in one step, and
    // never a degenerate box.
    g = std::isfinite(g) ? std::clamp(g, 0.5, 2.0) : 1.0;
  }
  return Box::from_centre(prior.cx(), prior.cy(), t.last_frame_box.w * g, t.last_frame_box.h * g);
}

void StreamTracker::plan_region(const Target& t, const cv::Matx22d& J, const cv::Vec2d& v,
                                double dt, TargetResult& r) const {
  SearchRequest& q = r.search;
  const Box& prior = r.predicted;
  const double standard = detector_->standard_crop_side(q.prior);
  q.crop_side = standard;
  if (!params_.adaptive_region) {
    r.search_side = standard;
    return;
  }
  // S = k·sqrt((w+p)(h+p)), k from the displacement expected this step.
  const double speed = std::hypot(v[0], v[1]) * dt;
  r.search_side = search_region_side(prior.w, prior.h, speed, params_.region.theta_v);
  // The region's half-width also covers region_sigmas standard deviations
  // of the predicted centre (covariance carried into the frame by J).
  const auto& V = t.kf.covariance();
  const cv::Matx22d P(V(0, 0), V(0, 1), V(1, 0), V(1, 1));
  const cv::Matx22d Pf = J * P * J.t();
  const double sigma = std::sqrt(std::max(Pf(0, 0), Pf(1, 1)));
  // The detector's own window spans about half a standard crop each way
  // at scale 1; NanoTrack's, (n−1)/2 cells of 16 px in a 255 crop.
  const double standard_half = standard * 0.47;
  const double half = std::max(
      {r.search_side / 2, params_.region_sigmas * sigma, params_.min_window_scale * standard_half});
  const double growth = std::clamp(half / standard_half, 1.0, params_.max_crop_growth);
  q.crop_side = standard * growth;
  q.window_scale = half / (standard_half * growth);
}

cv::Point2d StreamTracker::search_centre(const Target& t, const Box& prior) const {
  const cv::Point2d last = t.last_frame_box.centre(), shift = prior.centre() - last;
  const double side = std::sqrt(std::max(1.0, t.last_frame_box.area()));
  return std::hypot(shift.x, shift.y) <= params_.predict_min_shift * side ? last : prior.centre();
}

void StreamTracker::plan_second_search(const Target& t, SearchRequest& q) const {
  const Box& last = t.last_frame_box;
  const cv::Point2d shift = q.centre - last.centre();
  const double side = std::sqrt(std::max(1.0, last.area()));
  if (!params_.second_search || std::hypot(shift.x, shift.y) <= params_.second_search_gap * side)
    return;
  q.extras.push_back({last.centre(), {last.w, last.h}, 0.0, 0.0});
  q.extra_max_overlap = params_.second_search_overlap;
}

void StreamTracker::plan_lost_search(Target& t, SearchRequest& q) {
  if (!params_.lost_and_found || t.coast_since < 0)
    return;
  const Box& last = t.last_frame_box;
  const cv::Size2d prior(last.w, last.h);
  const double standard = detector_->standard_crop_side(prior);
  q.extras.push_back(
      {last.centre(), prior, standard * params_.lost_crop_growth, params_.reacquire_score});
  if (!at_least(time_ - t.coast_since, params_.lost_scan_after) || params_.lost_scan_tiles <= 0)
    return;
  // Standard crops overlapping by a fifth tile the frame; each frame scans
  // the next few, so a lost target costs a few detections a frame.
  const double W = frame_.bgr.cols, H = frame_.bgr.rows, step = 0.8 * standard;
  const int nx = W > standard ? int(std::ceil((W - standard) / step)) + 1 : 1;
  const int ny = H > standard ? int(std::ceil((H - standard) / step)) + 1 : 1;
  const auto centre = [&](int i, int n, double extent) {
    return n == 1 ? extent / 2 : std::min(standard / 2 + i * step, extent - standard / 2);
  };
  for (int k = 0; k < std::min(params_.lost_scan_tiles, nx * ny); ++k) {
    const int tile = t.scan_next++ % (nx * ny);
    q.extras.push_back({{centre(tile % nx, nx, W), centre(tile / nx, ny, H)},
                        prior,
                        0.0,
                        params_.reacquire_score});
  }
}

TargetResult StreamTracker::finish(int id, const Detection& det) {
  Target& t = targets_.at(id);
  TargetResult& r = t.pending;
  const double dt = std::max(1e-3, time_ - t.last_time);
  r.confidence = det.confidence;
  r.from_extra = det.from_extra;
  t.last_time = time_;
  const bool confident = det.confidence > params_.theta_d;
  if (!params_.predict || confident) {
    // Without MP the detector's answer is always taken (upstream behaviour).
    if (params_.predict && params_.mix_static) {
      const double s2 = std::max(1.0, det.box.area());
      const double b = params_.mix_memory;
      for (int i = 0; i < t.hypothesis_count; ++i) {
        const cv::Point2d d = t.hypotheses[i] - det.box.centre();
        t.errors[i] = (1 - b) * t.errors[i] + b * (d.dot(d) / s2 + 1e-6);
      }
    }
    if (params_.predict && params_.predict_scale && det.raw.valid()) {
      // α-β filter on the log side: r = log side(raw) − predicted log side.
      const double predicted = t.log_side + t.growth * dt;
      const double r = 0.5 * std::log(det.raw.area()) - predicted;
      t.log_side = predicted + params_.scale_alpha * r;
      t.growth = std::clamp(t.growth + params_.scale_beta * r / dt, -params_.max_growth,
                            params_.max_growth);
    }
    // A homography degenerate at the target (it sends it towards infinity)
    // must not poison the filter: that frame's measurement is skipped.
    const Box measured = to_reference(det.box);
    if (det.from_extra >= 0 && finite(measured)) {
      // Found where the motion model did not look: the model restarts there.
      t.kf = KalmanFilter(params_.kalman, measured);
      t.errors = {1, 1, 1};
      t.log_side = 0.5 * std::log(std::max(1.0, det.box.area()));
      t.growth = 0;
    } else if (finite(measured)) {
      t.kf.update(measured);
    }
    r.updated = true;
    r.box = params_.output_posterior && params_.predict ? to_frame(t.kf.box()) : det.box;
    r.state = TrackState::Tracking;
    t.coast_since = -1;
    t.scan_next = 0;
  } else {
    t.log_side += t.growth * dt; // the scale filter coasts too
    // Coasting: the filter's prediction carries the target through.
    r.box = to_frame(t.kf.box());
    if (!finite(r.box))
      r.box = t.last_frame_box;
    if (t.coast_since < 0)
      t.coast_since = time_;
    r.state = at_least(time_ - t.coast_since, params_.lost_after) ? TrackState::Lost
                                                                  : TrackState::Coasting;
  }
  if (t.duplicate) // another, older track follows the same object: this one ends
    r.state = TrackState::Lost;
  // A box wholly outside the frame is nowhere the detector can look: the
  // target has left (or a homography degenerate at it sent the box there,
  // and a confident answer on the crop's padding kept it there). It ends.
  if (!frame_.bgr.empty() && !clipped_to_frame(r.box, frame_.bgr.cols, frame_.bgr.rows))
    r.state = TrackState::Lost;
  t.state = r.state;
  t.last_ref = to_reference(r.box);
  t.last_frame_box = r.box;
  // What clients draw as "where it goes next": one interval ahead, on a copy.
  KalmanFilter ahead = t.kf;
  ahead.predict(1.0);
  r.next_predicted = to_frame(ahead.box());
  const cv::Matx22d J = jacobian_at(H_, t.kf.box().centre());
  const cv::Vec2d v = J * cv::Vec2d(ahead.velocity().x, ahead.velocity().y);
  r.next_search_side = search_region_side(r.next_predicted.w, r.next_predicted.h,
                                          std::hypot(v[0], v[1]), params_.region.theta_v);
  const auto& V = t.kf.covariance();
  for (int i = 0; i < 6; ++i)
    r.covariance[size_t(i)] = V(i, i);
  return r;
}

std::vector<int> StreamTracker::end_frame() {
  if (params_.decouple && handover_pending_)
    hand_over();
  handover_pending_ = false;
  mark_duplicates();
  // Lifecycle: a lost track is published once as lost, then removed.
  std::vector<int> removed;
  for (auto it = targets_.begin(); it != targets_.end();)
    if (it->second.state == TrackState::Lost) {
      removed.push_back(it->first);
      it = targets_.erase(it);
    } else {
      ++it;
    }
  return removed;
}

void StreamTracker::mark_duplicates() {
  if (!params_.predict || params_.merge_after <= 0) // the baseline stays upstream's
    return;
  for (auto a = targets_.begin(); a != targets_.end(); ++a)
    for (auto b = std::next(a); b != targets_.end(); ++b) { // b is the younger (larger id)
      Target& young = b->second;
      if (a->second.state == TrackState::Lost || young.state == TrackState::Lost ||
          iou(a->second.last_frame_box, young.last_frame_box) < params_.merge_overlap) {
        young.overlap_since.erase(a->first);
        continue;
      }
      const double since = young.overlap_since.emplace(a->first, time_).first->second;
      if (at_least(time_ - since, params_.merge_after))
        young.duplicate = true;
    }
}

void StreamTracker::hand_over() {
  // The current frame becomes the reference; every state is mapped into it:
  // centre by H, size from the mapped corners, velocity and covariance by
  // the Jacobian of H at the target.
  for (auto& [id, t] : targets_) {
    const State s = t.kf.state();
    const Box ref_box = t.kf.box();
    const Box fb = to_frame(ref_box);
    const cv::Matx22d J = jacobian_at(H_, ref_box.centre());
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 2; ++c)
        A(r, c) = A(r + 4, c + 4) = J(r, c);
    A(2, 2) = ref_box.w > 0 ? fb.w / ref_box.w : 1;
    A(3, 3) = ref_box.h > 0 ? fb.h / ref_box.h : 1;
    State s2;
    s2 << fb.cx(), fb.cy(), fb.w, fb.h, J(0, 0) * s(4) + J(0, 1) * s(5),
        J(1, 0) * s(4) + J(1, 1) * s(5);
    t.kf.reset(s2, A * t.kf.covariance() * A.transpose());
    t.last_ref = to_frame(t.last_ref);
  }
  H_ = H_inv_ = cv::Matx33d::eye();
}

void StreamTracker::share_predictions(std::map<int, SearchRequest>& requests) const {
  if (!params_.predict || !params_.avoid_other_targets || requests.size() < 2)
    return;
  for (auto& [id, q] : requests) {
    q.avoid.clear();
    for (const auto& [other, t] : targets_)
      if (other != id)
        q.avoid.push_back(t.pending.predicted);
  }
}

FrameResult StreamTracker::process(const cv::Mat& bgr, double time) {
  FrameResult out;
  out.motion = begin_frame(bgr, time);
  const auto requests = plan_frame();
  std::vector<Detection> detections;
  for (const auto& [id, q] : requests)
    detections.push_back(search(*detector_, frame_, *targets_.at(id).tmpl, q));
  for (size_t i = 0; i < requests.size(); ++i)
    out.targets.push_back(finish(requests[i].first, detections[i]));
  out.removed = end_frame();
  return out;
}

} // namespace motiontrack
