#include "pipeline/track/byte_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "pipeline/common/assignment.h"

namespace motiontrack {
namespace {

// The noise of position and of velocity per frame, as fractions of the
// box's height (ByteTrack's, from SORT's descendants).
constexpr double kPositionNoise = 1.0 / 20, kVelocityNoise = 1.0 / 160;

using Measurement = Eigen::Matrix<double, 4, 1>; // cx, cy, w/h, h

Measurement measure(const Box& b) {
  return {b.cx(), b.cy(), b.w / std::max(b.h, 1e-6), b.h};
}

// Removes the entries of `from` at the given positions of it.
void erase_used(std::vector<size_t>& from, const std::vector<bool>& used) {
  std::vector<size_t> kept;
  for (size_t i = 0; i < from.size(); ++i)
    if (!used[i])
      kept.push_back(from[i]);
  from = std::move(kept);
}

} // namespace

Box ByteTracker::Track::box() const {
  const double h = std::max(mean(3), 1.0), w = std::max(mean(2) * h, 1.0);
  return Box::from_centre(mean(0), mean(1), w, h);
}

ByteTracker::ByteTracker(const ByteTrackParams& params) : params_(params) {}

ByteTracker::Track ByteTracker::start(const ScoredBox& d) {
  Track t;
  t.mean.setZero();
  t.mean.head<4>() = measure(d.box);
  const double h = d.box.h;
  Eigen::Matrix<double, 8, 1> sd;
  sd << 2 * kPositionNoise * h, 2 * kPositionNoise * h, 1e-2, 2 * kPositionNoise * h,
      10 * kVelocityNoise * h, 10 * kVelocityNoise * h, 1e-5, 10 * kVelocityNoise * h;
  t.cov = sd.array().square().matrix().asDiagonal();
  t.score = d.score;
  return t;
}

void ByteTracker::predict(Track& t) {
  const double h = t.mean(3);
  Eigen::Matrix<double, 8, 1> sd;
  sd << kPositionNoise * h, kPositionNoise * h, 1e-2, kPositionNoise * h, kVelocityNoise * h,
      kVelocityNoise * h, 1e-5, kVelocityNoise * h;
  Covariance F = Covariance::Identity();
  F.topRightCorner<4, 4>().setIdentity();
  t.mean = F * t.mean; // x = F x
  t.cov = F * t.cov * F.transpose() +
          Covariance(sd.array().square().matrix().asDiagonal()); // P = F P Fᵀ + Q
}

void ByteTracker::correct(Track& t, const ScoredBox& d) {
  const double h = t.mean(3);
  Measurement sd(kPositionNoise * h, kPositionNoise * h, 1e-1, kPositionNoise * h);
  const Eigen::Matrix4d R = sd.array().square().matrix().asDiagonal();
  const Eigen::Matrix4d S = t.cov.topLeftCorner<4, 4>() + R;               // S = H P Hᵀ + R
  const Eigen::Matrix<double, 8, 4> K = t.cov.leftCols<4>() * S.inverse(); // K = P Hᵀ S⁻¹
  t.mean += K * (measure(d.box) - t.mean.head<4>());                       // x += K (z − H x)
  t.cov -= K * t.cov.topRows<4>();                                         // P = (I − K H) P
  t.score = d.score;
  t.frames_unmatched = 0;
}

std::vector<std::pair<size_t, size_t>> ByteTracker::associate(std::vector<size_t>& tracks,
                                                              std::vector<size_t>& detections,
                                                              const std::vector<ScoredBox>& d,
                                                              double min_iou) const {
  const int rows = int(tracks.size()), cols = int(detections.size());
  std::vector<double> cost(size_t(rows) * size_t(cols), std::numeric_limits<double>::infinity());
  for (int r = 0; r < rows; ++r) {
    const Box b = tracks_[tracks[size_t(r)]].box();
    for (int c = 0; c < cols; ++c)
      if (const double o = iou(b, d[detections[size_t(c)]].box); o >= min_iou)
        cost[size_t(r) * size_t(cols) + size_t(c)] = 1 - o;
  }
  const std::vector<int> column = min_cost_assignment(cost, rows, cols);
  std::vector<std::pair<size_t, size_t>> pairs;
  std::vector<bool> track_used(tracks.size()), detection_used(detections.size());
  for (int r = 0; r < rows; ++r)
    if (column[size_t(r)] >= 0) {
      pairs.emplace_back(tracks[size_t(r)], detections[size_t(column[size_t(r)])]);
      track_used[size_t(r)] = detection_used[size_t(column[size_t(r)])] = true;
    }
  erase_used(tracks, track_used);
  erase_used(detections, detection_used);
  return pairs;
}

std::vector<ByteTrackOutput> ByteTracker::update(const std::vector<ScoredBox>& d) {
  const bool first_frame = tracks_.empty() && next_id_ == 1;
  for (Track& t : tracks_) {
    predict(t);
    ++t.frames_unmatched;
  }
  std::vector<size_t> high, low, pool, tentative;
  for (size_t i = 0; i < d.size(); ++i)
    if (d[i].score >= params_.high_score)
      high.push_back(i);
    else if (d[i].score >= params_.low_score)
      low.push_back(i);
  for (size_t k = 0; k < tracks_.size(); ++k)
    (tracks_[k].state == TrackState::Tentative ? tentative : pool).push_back(k);

  // First round: every confirmed track, lost ones too, against the
  // confident detections.
  for (const auto& [k, i] : associate(pool, high, d, params_.first_iou)) {
    correct(tracks_[k], d[i]);
    tracks_[k].state = TrackState::Tracking;
  }
  // Second: the tracks that were followed until now and found no confident
  // detection, against the weak ones; those still unmatched are lost.
  std::vector<size_t> followed_left;
  for (size_t k : pool)
    if (tracks_[k].state == TrackState::Tracking)
      followed_left.push_back(k);
  for (const auto& [k, i] : associate(followed_left, low, d, params_.second_iou))
    correct(tracks_[k], d[i]);
  for (size_t k : followed_left)
    tracks_[k].state = TrackState::Lost;
  // A new track is confirmed by a match on its second frame, else dropped.
  for (const auto& [k, i] : associate(tentative, high, d, params_.unconfirmed_iou)) {
    correct(tracks_[k], d[i]);
    tracks_[k].state = TrackState::Tracking;
    tracks_[k].id = next_id_++;
  }
  std::vector<Track> kept;
  std::vector<bool> dropped(tracks_.size(), false);
  for (size_t k : tentative)
    dropped[k] = true;
  for (size_t k = 0; k < tracks_.size(); ++k)
    if (!dropped[k] && !(tracks_[k].state == TrackState::Lost &&
                         tracks_[k].frames_unmatched > params_.max_lost_frames))
      kept.push_back(tracks_[k]);
  tracks_ = std::move(kept);
  // The confident detections left start tracks; on the tracker's first
  // frame they are confirmed at once (there is nothing to confuse them with).
  for (size_t i : high)
    if (d[i].score >= params_.start_score) {
      Track t = start(d[i]);
      if (first_frame) {
        t.state = TrackState::Tracking;
        t.id = next_id_++;
      }
      tracks_.push_back(t);
    }
  return followed();
}

std::vector<ByteTrackOutput> ByteTracker::coast() {
  std::vector<ByteTrackOutput> out;
  for (Track& t : tracks_) {
    predict(t);
    ++t.frames_unmatched;
    if (t.state == TrackState::Tracking && t.id > 0)
      out.push_back({t.id, t.box(), t.score});
  }
  return out;
}

std::vector<ByteTrackOutput> ByteTracker::followed() const {
  std::vector<ByteTrackOutput> out;
  for (const Track& t : tracks_)
    if (t.state == TrackState::Tracking && t.id > 0 && t.frames_unmatched == 0)
      out.push_back({t.id, t.box(), t.score});
  return out;
}

} // namespace motiontrack
