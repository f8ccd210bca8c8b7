#include "pipeline/track/auto_targets.h"

#include <algorithm>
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

} // namespace

AutoTargetRound AutoTargets::end_departed(StreamTracker& tracker, const cv::Size& frame,
                                          const std::vector<TargetResult>& results) {
  AutoTargetRound round;
  for (const TargetResult& t : results)
    if (outside_share(t.box, frame) >= params_.outside_share && tracker.remove_target(t.id)) {
      unconfirmed_.erase(t.id);
      round.ended.emplace_back(t.id, "left the frame");
    }
  return round;
}

AutoTargetRound AutoTargets::apply(StreamTracker& tracker, const cv::Mat& bgr, double time,
                                   const std::vector<TargetResult>& results,
                                   const std::vector<ScoredBox>& detections) {
  AutoTargetRound round = end_departed(tracker, bgr.size(), results);
  std::vector<const TargetResult*> live;
  for (const TargetResult& t : results)
    if (std::none_of(round.ended.begin(), round.ended.end(),
                     [&](const auto& e) { return e.first == t.id; }))
      live.push_back(&t);
  // Targets against detections: the pairs of least total 1 − IoU among
  // those that overlap enough.
  const int rows = int(live.size()), cols = int(detections.size());
  std::vector<double> cost(size_t(rows) * size_t(cols), std::numeric_limits<double>::infinity());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (const double o = iou(live[size_t(r)]->box, detections[size_t(c)].box);
          o >= params_.cover_iou)
        cost[size_t(r) * size_t(cols) + size_t(c)] = 1 - o;
  const std::vector<int> column = min_cost_assignment(cost, rows, cols);
  std::vector<bool> covered(detections.size(), false);
  for (int r = 0; r < rows; ++r) {
    const int id = live[size_t(r)]->id;
    if (column[size_t(r)] >= 0) {
      covered[size_t(column[size_t(r)])] = true;
      unconfirmed_[id] = 0;
    } else if (++unconfirmed_[id] >= params_.unconfirmed_rounds && tracker.remove_target(id)) {
      unconfirmed_.erase(id);
      round.ended.emplace_back(id, "not seen");
    }
  }
  // A detection that overlaps any target at all, matched or not, starts
  // nothing: two targets on one object are worse than one missed.
  for (size_t c = 0; c < detections.size(); ++c) {
    const ScoredBox& d = detections[c];
    if (covered[c] || d.score < params_.start_score || d.box.w < params_.min_side ||
        d.box.h < params_.min_side || int(tracker.target_ids().size()) >= params_.max_targets)
      continue;
    const bool overlaps = std::any_of(live.begin(), live.end(), [&](const TargetResult* t) {
      return iou(t->box, d.box) >= params_.cover_iou;
    });
    if (overlaps)
      continue;
    const int id = tracker.add_target(bgr, d.box, time);
    unconfirmed_[id] = 0;
    round.started.push_back(id);
  }
  // Targets the tracker dropped by itself (lost) are forgotten here too.
  const std::vector<int> ids = tracker.target_ids();
  for (auto it = unconfirmed_.begin(); it != unconfirmed_.end();)
    it = std::find(ids.begin(), ids.end(), it->first) == ids.end() ? unconfirmed_.erase(it)
                                                                   : std::next(it);
  return round;
}

} // namespace motiontrack
