#include "pipeline/track/stream_tracker.h"

#include <set>

#include <gtest/gtest.h>

#include "pipeline/scene/synthetic_scene.h"

namespace motiontrack {
namespace {

std::shared_ptr<Detector> ncc() {
  DetectorParams p;
  p.kind = DetectorKind::Ncc;
  return Detector::create(p);
}

TEST(StreamTracker, FollowsEveryTargetOfShakingSyntheticScene) {
  SyntheticSceneParams sp;
  sp.targets = 3;
  sp.frames = 60;
  const SyntheticScene scene(sp);
  for (const std::string variant : {"baseline", "full"}) {
    StreamTracker tracker(TrackerParams::variant(variant), ncc());
    const cv::Mat f0 = scene.frame(0);
    std::vector<int> ids;
    for (const Box& b : scene.truth(0))
      ids.push_back(tracker.add_target(f0, b, 0));
    int good = 0, total = 0;
    for (int i = 1; i < sp.frames; ++i) {
      const FrameResult r = tracker.process(scene.frame(i), i);
      ASSERT_EQ(r.targets.size(), ids.size());
      const auto truth = scene.truth(i);
      for (size_t k = 0; k < ids.size(); ++k) {
        EXPECT_EQ(r.targets[k].id, ids[k]);
        good += iou(r.targets[k].box, truth[k]) > 0.5;
        ++total;
      }
    }
    // Targets cross and hide one another in this scene, so a short loss is
    // allowed; the tracker must hold on to most of them.
    EXPECT_GT(double(good) / total, 0.75) << variant;
  }
}

TEST(StreamTracker, CameraMotionIsSharedAndReported) {
  SyntheticSceneParams sp;
  sp.targets = 2;
  sp.shake_px = 8;
  const SyntheticScene scene(sp);
  StreamTracker tracker(TrackerParams::variant("full"), ncc());
  for (const Box& b : scene.truth(0))
    tracker.add_target(scene.frame(0), b, 0);
  int applied = 0;
  for (int i = 1; i < 20; ++i)
    applied += tracker.process(scene.frame(i), i).motion.applied;
  EXPECT_GE(applied, 15); // a textured scene: decoupling applies on most frames
}

// A second measurement (an object detector's box) pulls the target's
// output towards it, and is refused for an unknown id or an empty box.
TEST(StreamTracker, ACorrectionPullsTheTargetTowardsTheOtherDetectorsBox) {
  const SyntheticScene scene(SyntheticSceneParams{});
  StreamTracker tracker(TrackerParams::variant("full"), ncc());
  cv::Mat img = scene.frame(0);
  tracker.process(img, 0);
  const int id = tracker.add_target(img, scene.truth(0)[0], 0);
  tracker.process(scene.frame(1), 1);
  const Box before = tracker.target_boxes().at(0);
  Box other = before;
  other.x += 20;
  ASSERT_TRUE(tracker.correct_target(id, other));
  const Box after = tracker.target_boxes().at(0);
  EXPECT_GT(after.x, before.x + 1) << "the correction moved nothing";
  EXPECT_LT(after.x, other.x) << "one measurement does not replace the filter's state";
  EXPECT_FALSE(tracker.correct_target(id + 1, other));
  EXPECT_FALSE(tracker.correct_target(id, Box{10, 10, 0, 5}));
}

TEST(StreamTracker, IdsAreNeverReused) {
  SyntheticSceneParams sp;
  const SyntheticScene scene(sp);
  StreamTracker tracker(TrackerParams{}, ncc());
  const cv::Mat f0 = scene.frame(0);
  const int a = tracker.add_target(f0, scene.truth(0)[0], 0);
  const int b = tracker.add_target(f0, scene.truth(0)[1], 0);
  EXPECT_NE(a, b);
  EXPECT_TRUE(tracker.remove_target(a));
  EXPECT_FALSE(tracker.remove_target(a));
  const int c = tracker.add_target(f0, scene.truth(0)[0], 0);
  EXPECT_GT(c, b);
  EXPECT_EQ(tracker.target_ids(), (std::vector<int>{b, c}));
}

// A standby taking over keeps the primary's ids; later ids continue after
// the largest, and an id in use is refused.
TEST(StreamTracker, GivenIdsAreKeptAndLaterIdsContinueAfterThem) {
  SyntheticSceneParams sp;
  const SyntheticScene scene(sp);
  StreamTracker tracker(TrackerParams{}, ncc());
  const cv::Mat f0 = scene.frame(0);
  EXPECT_EQ(tracker.add_target(f0, scene.truth(0)[0], 0, 7), 7);
  EXPECT_EQ(tracker.add_target(f0, scene.truth(0)[1], 0, 3), 3);
  EXPECT_THROW(tracker.add_target(f0, scene.truth(0)[1], 0, 7), std::invalid_argument);
  EXPECT_EQ(tracker.add_target(f0, scene.truth(0)[1], 0), 8);
  EXPECT_EQ(tracker.target_ids(), (std::vector<int>{3, 7, 8}));
}

TEST(StreamTracker, CoastsWhenConfidenceIsLow) {
  SyntheticSceneParams sp;
  sp.targets = 1;
  const SyntheticScene scene(sp);
  TrackerParams p = TrackerParams::variant("full");
  p.theta_d = 1.01; // nothing is ever confident enough
  StreamTracker tracker(p, ncc());
  tracker.add_target(scene.frame(0), scene.truth(0)[0], 0);
  const FrameResult r = tracker.process(scene.frame(1), 1);
  ASSERT_EQ(r.targets.size(), 1u);
  EXPECT_EQ(r.targets[0].state, TrackState::Coasting);
  EXPECT_FALSE(r.targets[0].updated);
}

// A detector (a mock, for the tracker's logic only) that sees a target at
// a fixed centre whose side grows 10 % per frame, and smooths its output
// towards the prior as NanoTrack does (lr 0.3).
class GrowingTargetDetector final : public Detector {
public:
  std::string name() const override { return "growing"; }
  double standard_crop_side(cv::Size2d t) const override { return 2 * std::max(t.width, t.height); }
  std::unique_ptr<TargetTemplate> make_template(const DetectorFrame&, const Box&) override {
    return std::make_unique<TargetTemplate>();
  }
  Detection detect(const DetectorFrame&, const TargetTemplate&, const SearchRequest& q) override {
    side *= 1.1;
    priors.push_back(q.prior.width);
    Detection d;
    d.raw = Box::from_centre(100, 100, side, side);
    const double w = q.prior.width * 0.7 + side * 0.3;
    d.box = Box::from_centre(100, 100, w, w);
    d.confidence = 1;
    return d;
  }
  double side = 20;
  std::vector<double> priors;
};

// A detector (a mock, for search()'s choice only) that answers each search
// from a table by its centre: the box and score it "finds" there.
class TableDetector final : public Detector {
public:
  std::string name() const override { return "table"; }
  double standard_crop_side(cv::Size2d t) const override { return 2 * std::max(t.width, t.height); }
  std::unique_ptr<TargetTemplate> make_template(const DetectorFrame&, const Box&) override {
    return std::make_unique<TargetTemplate>();
  }
  Detection detect(const DetectorFrame&, const TargetTemplate&, const SearchRequest& q) override {
    centres.push_back(q.centre);
    windows.push_back(q.window_scale);
    Detection d;
    d.box = d.raw = q.centre.x < 100 ? near : far;
    d.confidence = q.centre.x < 100 ? near_score : far_score;
    return d;
  }
  Box near = Box::from_centre(50, 50, 20, 20), far = Box::from_centre(150, 50, 20, 20);
  double near_score = 0.9, far_score = 0.8;
  std::vector<cv::Point2d> centres;
  std::vector<double> windows;
};

TEST(Search, WithoutASecondSearchTheDetectorRunsOnce) {
  TableDetector det;
  SearchRequest q;
  q.centre = q.window_centre = {150, 50};
  q.prior = {20, 20};
  const Detection d = search(det, DetectorFrame{}, TargetTemplate{}, q);
  EXPECT_EQ(det.centres.size(), 1u);
  EXPECT_EQ(d.from_extra, -1);
  EXPECT_DOUBLE_EQ(d.box.cx(), 150);
}

TEST(Search, AnExtraSearchWinsOnlyWithAnotherObjectAndAHigherScore) {
  TableDetector det;
  SearchRequest q;
  q.centre = q.window_centre = {150, 50}; // the motion model's search: finds `far`, 0.8
  q.prior = {20, 20};
  q.window_scale = 0.5;
  q.extras.push_back({{50, 50}, {20, 20}, 0.0, 0.0}); // the plain one: `near`, 0.9
  Detection d = search(det, DetectorFrame{}, TargetTemplate{}, q);
  ASSERT_EQ(det.centres.size(), 2u);
  EXPECT_DOUBLE_EQ(det.centres[1].x, 50);
  EXPECT_DOUBLE_EQ(det.windows[1], 1.0) << "the plain search has the detector's own window";
  EXPECT_EQ(d.from_extra, 0);
  EXPECT_DOUBLE_EQ(d.box.cx(), 50);

  q.extras[0].min_score = 0.95; // above its answer's score: not taken
  d = search(det, DetectorFrame{}, TargetTemplate{}, q);
  EXPECT_EQ(d.from_extra, -1);
  q.extras[0].min_score = 0;

  det.near_score = 0.7; // lower: the planned search's answer stands
  d = search(det, DetectorFrame{}, TargetTemplate{}, q);
  EXPECT_EQ(d.from_extra, -1);
  EXPECT_DOUBLE_EQ(d.box.cx(), 150);

  det.near_score = 0.95; // higher, but the same object: still the planned one
  det.near = Box::from_centre(148, 50, 20, 20);
  d = search(det, DetectorFrame{}, TargetTemplate{}, q);
  EXPECT_EQ(d.from_extra, -1);
  EXPECT_DOUBLE_EQ(d.box.cx(), 150);
}

// A detector (a mock) that finds its target wherever it looks, offset by
// nothing: the search centre is what the tracker planned.
class AnywhereDetector final : public Detector {
public:
  std::string name() const override { return "anywhere"; }
  double standard_crop_side(cv::Size2d t) const override { return 2 * std::max(t.width, t.height); }
  std::unique_ptr<TargetTemplate> make_template(const DetectorFrame&, const Box&) override {
    return std::make_unique<TargetTemplate>();
  }
  Detection detect(const DetectorFrame&, const TargetTemplate&, const SearchRequest& q) override {
    Detection d;
    d.box = d.raw = Box::from_centre(q.centre.x, q.centre.y, q.prior.width, q.prior.height);
    d.confidence = 1;
    return d;
  }
};

TEST(StreamTracker, ASecondSearchIsPlannedOnlyWhereThePlanStraysFromTheLastOutput) {
  const cv::Mat f(200, 400, CV_8UC3, cv::Scalar::all(90));
  TrackerParams p = TrackerParams::variant("mp");
  p.mix_static = false;
  p.second_search = true;
  p.second_search_gap = 0.25;
  StreamTracker tracker(p, std::make_shared<AnywhereDetector>());
  const int id = tracker.add_target(f, Box::from_centre(100, 100, 20, 20), 0);
  tracker.begin_frame(f, 1);
  SearchRequest q = tracker.plan(id);
  EXPECT_TRUE(q.extras.empty()) << "no velocity yet: the plan is the last output";
  tracker.finish(id, Detection{Box::from_centre(130, 100, 20, 20), {}, 1.0});
  tracker.end_frame();
  // The filter has a velocity now: its plan lies well ahead of the last output.
  tracker.begin_frame(f, 2);
  q = tracker.plan(id);
  ASSERT_GT(q.centre.x - 130, 0.25 * 20);
  ASSERT_EQ(q.extras.size(), 1u);
  EXPECT_DOUBLE_EQ(q.extras[0].centre.x, 130);
  EXPECT_DOUBLE_EQ(q.extras[0].prior.width, 20);
  EXPECT_DOUBLE_EQ(q.extras[0].crop_side, 0) << "the standard crop";

  p.second_search = false;
  StreamTracker off(p, std::make_shared<AnywhereDetector>());
  const int id2 = off.add_target(f, Box::from_centre(100, 100, 20, 20), 0);
  off.begin_frame(f, 1);
  off.plan(id2);
  off.finish(id2, Detection{Box::from_centre(130, 100, 20, 20), {}, 1.0});
  off.end_frame();
  off.begin_frame(f, 2);
  EXPECT_TRUE(off.plan(id2).extras.empty());
}

TEST(StreamTracker, ALostTargetIsSearchedWiderThenAcrossTheFrame) {
  const cv::Mat f(200, 400, CV_8UC3, cv::Scalar::all(90));
  TrackerParams p = TrackerParams::variant("mp");
  p.lost_scan_after = 3;
  p.lost_scan_tiles = 4;
  auto det = std::make_shared<TableDetector>();
  det->near_score = det->far_score = 0.1; // below θd everywhere: the target coasts
  StreamTracker tracker(p, det);
  const int id = tracker.add_target(f, Box::from_centre(50, 50, 20, 20), 0);
  std::set<std::pair<int, int>> scanned;
  for (int i = 1; i <= 30; ++i) {
    tracker.begin_frame(f, i);
    const SearchRequest q = tracker.plan(id);
    if (i == 1)
      EXPECT_TRUE(q.extras.empty()) << "tracking: no lost search";
    if (i >= 2) {
      ASSERT_GE(q.extras.size(), 1u);
      EXPECT_DOUBLE_EQ(q.extras[0].crop_side, 2 * 2 * 20)
          << "the wider crop around the last output";
      EXPECT_DOUBLE_EQ(q.extras[0].min_score, p.reacquire_score);
    }
    if (i >= 2 + 3)
      EXPECT_EQ(q.extras.size(), 5u) << "frame " << i << ": the wider crop and four tiles";
    for (size_t k = 1; k < q.extras.size(); ++k)
      scanned.insert({int(q.extras[k].centre.x), int(q.extras[k].centre.y)});
    EXPECT_EQ(
        tracker.finish(id, search(*det, tracker.detector_frame(), tracker.target_template(id), q))
            .state,
        TrackState::Coasting);
    tracker.end_frame();
  }
  // Standard crops of 40 px stepping 32 px over 400 x 200: 13 x 6 tiles,
  // all visited in 27 frames of four, none reaching out of the frame.
  EXPECT_EQ(scanned.size(), 78u);
  for (const auto& [x, y] : scanned) {
    EXPECT_GE(x, 20);
    EXPECT_LE(x, 380);
    EXPECT_GE(y, 20);
    EXPECT_LE(y, 180);
  }
}

TEST(StreamTracker, ATargetWhoseBoxLeavesTheFrameIsLostNotTrackedThere) {
  const cv::Mat f(200, 400, CV_8UC3, cv::Scalar::all(90));
  StreamTracker tracker(TrackerParams::variant("full"), std::make_shared<AnywhereDetector>());
  const int id = tracker.add_target(f, Box::from_centre(100, 100, 20, 20), 0);
  tracker.begin_frame(f, 1);
  tracker.plan(id);
  // Half out at the left edge: still tracked.
  EXPECT_EQ(tracker.finish(id, Detection{Box::from_centre(2, 100, 20, 20), {}, 1.0}).state,
            TrackState::Tracking);
  EXPECT_TRUE(tracker.end_frame().empty());
  tracker.begin_frame(f, 2);
  tracker.plan(id);
  // A confident answer far outside (as on a crop of padding): lost, and gone.
  const TargetResult r =
      tracker.finish(id, Detection{Box::from_centre(-4195, -2087, 20, 20), {}, 1.0});
  EXPECT_EQ(r.state, TrackState::Lost);
  EXPECT_EQ(tracker.end_frame(), std::vector<int>{id});
}

TEST(StreamTracker, AFoundTargetRestartsItsMotionModelThere) {
  const cv::Mat f(200, 400, CV_8UC3, cv::Scalar::all(90));
  TrackerParams p = TrackerParams::variant("mp");
  p.mix_static = false;
  StreamTracker tracker(p, std::make_shared<AnywhereDetector>());
  const int id = tracker.add_target(f, Box::from_centre(100, 100, 20, 20), 0);
  for (int i = 1; i <= 3; ++i) { // moving right, 10 px a frame
    tracker.begin_frame(f, i);
    tracker.plan(id);
    tracker.finish(id, Detection{Box::from_centre(100 + 10 * i, 100, 20, 20), {}, 1.0});
    tracker.end_frame();
  }
  tracker.begin_frame(f, 4);
  tracker.plan(id);
  Detection found{Box::from_centre(300, 150, 20, 20), {}, 0.9};
  found.from_extra = 0;
  const TargetResult r = tracker.finish(id, found);
  EXPECT_EQ(r.from_extra, 0);
  EXPECT_DOUBLE_EQ(r.box.cx(), 300);
  EXPECT_NEAR(r.next_predicted.cx(), 300, 1e-9) << "velocity 0: the next prediction stays put";
  EXPECT_NEAR(r.next_predicted.cy(), 150, 1e-9);
}

TEST(StreamTracker, TheYoungerOfTwoTracksOnOneObjectIsLost) {
  const cv::Mat f(200, 400, CV_8UC3, cv::Scalar::all(90));
  TrackerParams p = TrackerParams::variant("full");
  p.merge_overlap = 0.8;
  p.merge_after = 4;
  StreamTracker tracker(p, std::make_shared<AnywhereDetector>());
  const int old_id = tracker.add_target(f, Box::from_centre(100, 100, 20, 20), 0);
  const int young_id = tracker.add_target(f, Box::from_centre(101, 100, 20, 20), 0);
  const int apart = tracker.add_target(f, Box::from_centre(300, 100, 20, 20), 0);
  std::vector<int> removed;
  int lost_on = -1;
  for (int i = 1; i <= 10 && removed.empty(); ++i) {
    const FrameResult r = tracker.process(f, i);
    for (const auto& t : r.targets)
      if (t.id == young_id && t.state == TrackState::Lost)
        lost_on = i;
    removed = r.removed;
  }
  EXPECT_EQ(removed, std::vector<int>{young_id});
  EXPECT_EQ(lost_on, 6) << "overlapping since frame 1, marked on frame 5, published lost on 6";
  EXPECT_EQ(tracker.target_ids(), (std::vector<int>{old_id, apart}));

  p.merge_after = 0; // never
  StreamTracker keep(p, std::make_shared<AnywhereDetector>());
  keep.add_target(f, Box::from_centre(100, 100, 20, 20), 0);
  keep.add_target(f, Box::from_centre(101, 100, 20, 20), 0);
  for (int i = 1; i <= 10; ++i)
    EXPECT_TRUE(keep.process(f, i).removed.empty());
}

TEST(StreamTracker, SizePriorFollowsAFastGrowingTarget) {
  const cv::Mat f(200, 200, CV_8UC3, cv::Scalar::all(90));
  double lag_on = 0, lag_off = 0;
  for (const bool predict_scale : {true, false}) {
    auto det = std::make_shared<GrowingTargetDetector>();
    TrackerParams p = TrackerParams::variant("mp");
    p.predict_scale = predict_scale;
    StreamTracker tracker(p, det);
    tracker.add_target(f, Box::from_centre(100, 100, 20, 20), 0);
    Box last;
    for (int i = 1; i <= 25; ++i)
      last = tracker.process(f, i).targets.at(0).box;
    (predict_scale ? lag_on : lag_off) = last.w / det->side;
  }
  // Anchored on the last size the output settles well below the target
  // (about 0.82 of it at 10 % per frame and lr 0.3); the predicted prior
  // catches up.
  EXPECT_LT(lag_off, 0.85);
  EXPECT_GT(lag_on, 0.95);
  EXPECT_LT(lag_on, 1.1);
}

TEST(StreamTracker, VariantNames) {
  const TrackerParams b = TrackerParams::variant("baseline");
  EXPECT_FALSE(b.decouple || b.predict || b.adaptive_region);
  const TrackerParams f = TrackerParams::variant("full");
  EXPECT_TRUE(f.decouple && f.predict && f.adaptive_region);
  const TrackerParams m = TrackerParams::variant("md+asr");
  EXPECT_TRUE(m.decouple && !m.predict && m.adaptive_region);
  EXPECT_THROW(TrackerParams::variant("fast"), std::invalid_argument);
}

TEST(StreamTracker, RefusesEmptyBox) {
  StreamTracker tracker(TrackerParams{}, ncc());
  const cv::Mat f(100, 100, CV_8UC3, cv::Scalar::all(50));
  EXPECT_THROW(tracker.add_target(f, Box{10, 10, 0, 5}, 0), std::invalid_argument);
}

} // namespace
} // namespace motiontrack
