#include "pipeline/track/auto_targets.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pipeline/common/assignment.h"

namespace motiontrack {
namespace {

// The share of a box outside a frame of size `frame`.
double outside_share(const Box& b, const cv::Size& frame) {
  if (!b.valid())
    return 1;
  const double x0 = std::max(b.x, 0.0), y0 = std::max(b.y, 0.0);
  const double x1 = std::min(b.x + b.w, double(frame.width));
  const double y1 = std::min(b.y + b.h, double(frame.height));
  const double inside = std::max(0.0, x1 - x0) * std::max(0.0, y1 - y0);
  return 1 - inside / b.area();
}

// Rounds' clocks are sums of frame intervals: a target unconfirmed for
// exactly not_seen_s must not survive on the last bit of a double.
constexpr double kClockSlack = 1e-9;

} // namespace

bool zone_holds(const Zone& zone, const cv::Point2d& p) {
  if (zone.size() < 3)
    return false;
  // Even-odd crossings of a ray to the right, and the edges themselves.
  bool inside = false;
  for (size_t i = 0, j = zone.size() - 1; i < zone.size(); j = i++) {
    const cv::Point2d& a = zone[i];
    const cv::Point2d& b = zone[j];
    const double cross = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
    const bool on_segment =
        std::abs(cross) <= 1e-9 * (1 + std::abs(b.x - a.x) + std::abs(b.y - a.y)) &&
        p.x >= std::min(a.x, b.x) && p.x <= std::max(a.x, b.x) && p.y >= std::min(a.y, b.y) &&
        p.y <= std::max(a.y, b.y);
    if (on_segment)
      return true;
    if ((a.y > p.y) != (b.y > p.y) && p.x < a.x + (b.x - a.x) * (p.y - a.y) / (b.y - a.y))
      inside = !inside;
  }
  return inside;
}

bool zones_allow(const AutoTargetParams& params, const Box& box) {
  const cv::Point2d foot{box.cx(), box.y + box.h};
  const auto holds = [&](const Zone& z) { return zone_holds(z, foot); };
  if (!params.start_zones.empty() &&
      std::none_of(params.start_zones.begin(), params.start_zones.end(), holds))
    return false;
  return std::none_of(params.no_start_zones.begin(), params.no_start_zones.end(), holds);
}

int AutoTargets::class_of(int id) const {
  const auto it = followed_.find(id);
  return it == followed_.end() ? -1 : it->second.class_id;
}

void AutoTargets::end(StreamTracker& tracker, int id, const Box& last_box, double seconds,
                      const std::string& reason, AutoTargetRound& round) {
  const auto it = followed_.find(id);
  std::unique_ptr<TargetTemplate> tmpl = tracker.release_target(id);
  if (!tmpl) { // the tracker has already let it go (lost): it ended then, not now
    if (it != followed_.end())
      followed_.erase(it);
    return;
  }
  if (it != followed_.end() && params_.reacquire_s > 0 && params_.max_remembered > 0) {
    if (int(remembered_.size()) >= params_.max_remembered)
      remembered_.erase(remembered_.begin());
    remembered_.push_back({id, it->second.class_id, seconds, last_box, std::move(tmpl)});
  }
  if (it != followed_.end())
    followed_.erase(it);
  round.ended.emplace_back(id, reason);
}

// Only the tracks remembered recently, of the detection's class, last seen
// near it, are asked (each ask is one detection by the tracker's
// detector); the best answer that finds the detection's box wins.
int AutoTargets::found_again(StreamTracker& tracker, const ScoredBox& d, double seconds) {
  remembered_.erase(std::remove_if(remembered_.begin(), remembered_.end(),
                                   [&](const Remembered& r) {
                                     return seconds - r.ended_s > params_.reacquire_s;
                                   }),
                    remembered_.end());
  Detector& detector = tracker.detector();
  SearchRequest q;
  q.centre = q.window_centre = d.box.centre();
  q.prior = {d.box.w, d.box.h};
  q.crop_side = detector.standard_crop_side(q.prior);
  size_t best = remembered_.size();
  double best_confidence = tracker.params().theta_d; // the tracker's own test of a detection
  for (size_t i = 0; i < remembered_.size(); ++i) {
    const Remembered& r = remembered_[i];
    const cv::Point2d gap = r.last_box.centre() - d.box.centre();
    if (r.class_id != d.class_id ||
        std::hypot(gap.x, gap.y) > params_.reacquire_reach * std::max(r.last_box.h, 1.0))
      continue;
    const Detection answer = detector.detect(tracker.detector_frame(), *r.tmpl, q);
    if (answer.confidence >= best_confidence && iou(answer.box, d.box) >= params_.reacquire_iou) {
      best = i;
      best_confidence = answer.confidence;
    }
  }
  if (best == remembered_.size())
    return 0;
  const int id = remembered_[best].id;
  remembered_.erase(remembered_.begin() + ptrdiff_t(best));
  return id;
}

AutoTargetRound AutoTargets::end_departed(StreamTracker& tracker, const AutoTargetFrame& frame,
                                          const std::vector<TargetResult>& results) {
  AutoTargetRound round;
  const std::vector<int> ids = tracker.target_ids();
  for (const TargetResult& t : results)
    if (outside_share(t.box, frame.bgr.size()) >= params_.outside_share &&
        std::find(ids.begin(), ids.end(), t.id) != ids.end())
      end(tracker, t.id, t.box, frame.seconds, "left the frame", round);
  return round;
}

AutoTargetRound AutoTargets::apply(StreamTracker& tracker, const AutoTargetFrame& frame,
                                   const std::vector<TargetResult>& results,
                                   const std::vector<ScoredBox>& detections,
                                   const MayStart& may_start) {
  AutoTargetRound round = end_departed(tracker, frame, results);
  std::vector<const TargetResult*> live;
  for (const TargetResult& t : results)
    if (std::none_of(round.ended.begin(), round.ended.end(),
                     [&](const auto& e) { return e.first == t.id; }))
      live.push_back(&t);
  std::vector<bool> covered(detections.size(), false);
  confirm_or_end(tracker, frame.seconds, live, detections, covered, round);
  start_uncovered(tracker, frame, live, detections, covered, may_start, round);
  forget_gone(tracker);
  return round;
}

// Targets against detections: the pairs of least total 1 − IoU among those
// of one class that overlap enough. A target given by someone else (a
// config, a command) covers detections but is never ended for want of
// one: the detector may not know what it is.
void AutoTargets::confirm_or_end(StreamTracker& tracker, double seconds,
                                 const std::vector<const TargetResult*>& live,
                                 const std::vector<ScoredBox>& detections,
                                 std::vector<bool>& covered, AutoTargetRound& round) {
  const int rows = int(live.size()), cols = int(detections.size());
  std::vector<double> cost(size_t(rows) * size_t(cols), std::numeric_limits<double>::infinity());
  for (int r = 0; r < rows; ++r) {
    const int cls = class_of(live[size_t(r)]->id);
    for (int c = 0; c < cols; ++c) {
      const ScoredBox& d = detections[size_t(c)];
      if (cls >= 0 && d.class_id != cls)
        continue;
      if (const double o = iou(live[size_t(r)]->box, d.box); o >= params_.cover_iou)
        cost[size_t(r) * size_t(cols) + size_t(c)] = 1 - o;
    }
  }
  const std::vector<int> column = min_cost_assignment(cost, rows, cols);
  for (int r = 0; r < rows; ++r) {
    const int id = live[size_t(r)]->id;
    if (column[size_t(r)] >= 0)
      covered[size_t(column[size_t(r)])] = true;
    const auto it = followed_.find(id);
    if (it == followed_.end())
      continue;
    Followed& f = it->second;
    const double since_last = seconds - f.last_round_s;
    f.last_round_s = seconds;
    if (column[size_t(r)] >= 0) {
      f.unseen_s = 0;
      round.confirmed.emplace_back(id, detections[size_t(column[size_t(r)])].score);
      if (params_.correct)
        tracker.correct_target(id, detections[size_t(column[size_t(r)])].box);
      continue;
    }
    // A round that saw nothing of the class says nothing about this one
    // (the light went, the detector missed the whole frame).
    const bool class_seen = std::any_of(detections.begin(), detections.end(),
                                        [&](const auto& d) { return d.class_id == f.class_id; });
    if (class_seen)
      f.unseen_s += since_last;
    if (f.unseen_s + kClockSlack >= params_.not_seen_s)
      end(tracker, id, live[size_t(r)]->box, seconds, "not seen", round);
  }
}

// A detection that overlaps any target at all, matched or not, starts
// nothing: two targets on one object are worse than one missed.
void AutoTargets::start_uncovered(StreamTracker& tracker, const AutoTargetFrame& frame,
                                  const std::vector<const TargetResult*>& live,
                                  const std::vector<ScoredBox>& detections,
                                  const std::vector<bool>& covered, const MayStart& may_start,
                                  AutoTargetRound& round) {
  std::vector<Box> taken;
  for (const TargetResult* t : live)
    taken.push_back(t->box);
  for (size_t c = 0; c < detections.size(); ++c) {
    const ScoredBox& d = detections[c];
    if (covered[c] || d.score < params_.start_score || d.box.w < params_.min_side ||
        d.box.h < params_.min_side || int(tracker.target_ids().size()) >= params_.max_targets ||
        !zones_allow(params_, d.box))
      continue;
    const bool overlaps = std::any_of(taken.begin(), taken.end(), [&](const Box& b) {
      return iou(b, d.box) >= params_.cover_iou;
    });
    if (overlaps || (may_start && !may_start(d)))
      continue;
    int id = 0, again = 0;
    try {
      again = found_again(tracker, d, frame.seconds);
      id = tracker.add_target(frame.bgr, d.box, frame.time, again);
    } catch (const std::exception& e) {
      round.failed.push_back(e.what());
      continue;
    }
    followed_[id] = Followed{d.class_id, frame.seconds, 0};
    round.started.push_back({id, d.box, d.class_id, d.score, again != 0});
  }
}

// Targets the tracker dropped by itself (lost) or that were removed are
// forgotten here too.
void AutoTargets::forget_gone(const StreamTracker& tracker) {
  const std::vector<int> ids = tracker.target_ids();
  for (auto it = followed_.begin(); it != followed_.end();)
    it = std::find(ids.begin(), ids.end(), it->first) == ids.end() ? followed_.erase(it)
                                                                   : std::next(it);
}

} // namespace motiontrack
