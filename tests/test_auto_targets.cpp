// Targets started, confirmed and ended by an object detector's boxes: the
// synthetic scene's true boxes stand in for the detector, the paper's
// tracker (NCC, model-free) follows the targets between rounds.
#include <gtest/gtest.h>

#include "pipeline/detect/detector.h"
#include "pipeline/scene/synthetic_scene.h"
#include "pipeline/track/auto_targets.h"

namespace motiontrack {
namespace {

std::shared_ptr<Detector> ncc() {
  DetectorParams p;
  p.kind = DetectorKind::Ncc;
  return Detector::create(p);
}

std::vector<ScoredBox> detections(const std::vector<Box>& boxes, float score = 0.9f,
                                  int class_id = 0) {
  std::vector<ScoredBox> out;
  for (const Box& b : boxes)
    out.push_back({b, score, class_id});
  return out;
}

// Frame f of a 25 fps stream.
AutoTargetFrame at(const cv::Mat& img, int f) {
  return {img, double(f), f / 25.0};
}

// Three rounds of five frames at 25 fps.
AutoTargetParams three_rounds() {
  AutoTargetParams p;
  p.not_seen_s = 15 / 25.0;
  return p;
}

// Rounds every 5 frames on the truth: every object gets one target, and
// keeps it.
TEST(AutoTargets, EachObjectGetsOneTargetAndKeepsIt) {
  SyntheticSceneParams sp;
  sp.pan_px = 0;
  const SyntheticScene scene(sp);
  StreamTracker tracker(TrackerParams::variant("full"), ncc());
  AutoTargets targets;
  std::vector<int> first;
  for (int f = 0; f < 40; ++f) {
    const cv::Mat img = scene.frame(f);
    const FrameResult r = tracker.process(img, f);
    if (f % 5 != 0)
      continue;
    const AutoTargetRound round =
        targets.apply(tracker, at(img, f), r.targets, detections(scene.truth(f)));
    if (f == 0) {
      EXPECT_EQ(round.started.size(), scene.truth(0).size());
      for (const StartedTarget& t : round.started)
        first.push_back(t.id);
    } else {
      EXPECT_TRUE(round.started.empty()) << "frame " << f << ": a second target on an object";
      EXPECT_TRUE(round.ended.empty()) << "frame " << f;
    }
  }
  EXPECT_EQ(tracker.target_ids(), first);
}

// A weak detection starts nothing; a small one neither.
TEST(AutoTargets, WeakAndTinyDetectionsStartNothing) {
  const SyntheticScene scene(SyntheticSceneParams{});
  StreamTracker tracker(TrackerParams::variant("full"), ncc());
  AutoTargets targets;
  const cv::Mat img = scene.frame(0);
  const FrameResult r = tracker.process(img, 0);
  const auto round = targets.apply(tracker, at(img, 0), r.targets,
                                   {{scene.truth(0)[0], 0.4f}, {{300, 300, 5, 5}, 0.95f}});
  EXPECT_TRUE(round.started.empty());
  EXPECT_TRUE(tracker.target_ids().empty());
}

// Once no detection covers a target for three rounds it ends, "not seen".
TEST(AutoTargets, ATargetNoDetectionConfirmsEndsNotSeen) {
  SyntheticSceneParams sp;
  sp.pan_px = 0;
  const SyntheticScene scene(sp);
  StreamTracker tracker(TrackerParams::variant("full"), ncc());
  AutoTargets targets(three_rounds());
  std::vector<std::pair<int, std::string>> ended;
  int started = 0;
  for (int f = 0; f < 30; ++f) {
    const cv::Mat img = scene.frame(f);
    const FrameResult r = tracker.process(img, f);
    if (f % 5 != 0)
      continue;
    // From frame 5 on, the detector no longer sees the first object.
    std::vector<Box> seen = scene.truth(f);
    if (f >= 5)
      seen.erase(seen.begin());
    const auto round = targets.apply(tracker, at(img, f), r.targets, detections(seen));
    if (f == 0)
      started = round.started.front().id;
    ended.insert(ended.end(), round.ended.begin(), round.ended.end());
  }
  ASSERT_EQ(ended.size(), 1u);
  EXPECT_EQ(ended[0].first, started);
  EXPECT_EQ(ended[0].second, "not seen");
}

// A target whose box has gone out of the frame ends, "left the frame".
TEST(AutoTargets, ATargetOutsideTheFrameEndsLeftTheFrame) {
  const SyntheticScene scene(SyntheticSceneParams{});
  StreamTracker tracker(TrackerParams::variant("full"), ncc());
  AutoTargets targets;
  cv::Mat img = scene.frame(0);
  tracker.process(img, 0);
  const int id = tracker.add_target(img, scene.truth(0)[0], 0);
  TargetResult outside;
  outside.id = id;
  outside.box = {630, 100, 40, 40}; // three quarters beyond the right edge
  const auto round = targets.end_departed(tracker, at(img, 0), {outside});
  ASSERT_EQ(round.ended.size(), 1u);
  EXPECT_EQ(round.ended[0].second, "left the frame");
  EXPECT_TRUE(tracker.target_ids().empty());
}

TEST(AutoTargets, ZonesHoldTheirInsideAndEdges) {
  const Zone square{{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  EXPECT_TRUE(zone_holds(square, {5, 5}));
  EXPECT_TRUE(zone_holds(square, {10, 5})); // on an edge
  EXPECT_TRUE(zone_holds(square, {0, 0}));  // a corner
  EXPECT_FALSE(zone_holds(square, {10.5, 5}));
  EXPECT_FALSE(zone_holds(square, {-1, -1}));
  const Zone ell{{0, 0}, {10, 0}, {10, 4}, {4, 4}, {4, 10}, {0, 10}}; // not convex
  EXPECT_TRUE(zone_holds(ell, {2, 8}));
  EXPECT_FALSE(zone_holds(ell, {8, 8}));
  EXPECT_FALSE(zone_holds(Zone{{0, 0}, {10, 10}}, {5, 5})); // two corners hold nothing
}

// A detection starts a track only where its feet (the middle of its box's
// bottom edge) stand in a start zone and in no no-start zone.
TEST(AutoTargets, TracksStartOnlyWhereTheZonesAllow) {
  AutoTargetParams p;
  p.start_zones = {{{0, 200}, {640, 200}, {640, 480}, {0, 480}}};    // the lower part of the frame
  p.no_start_zones = {{{500, 0}, {640, 0}, {640, 480}, {500, 480}}}; // but not the right edge
  EXPECT_TRUE(zones_allow(p, {100, 150, 40, 80}));                   // feet at 230
  EXPECT_FALSE(zones_allow(p, {100, 50, 40, 80}));  // feet at 130: above the start zone
  EXPECT_FALSE(zones_allow(p, {540, 150, 40, 80})); // in the no-start zone

  const SyntheticScene scene(SyntheticSceneParams{});
  StreamTracker tracker(TrackerParams::variant("full"), ncc());
  AutoTargets targets(p);
  const cv::Mat img = scene.frame(0);
  const FrameResult r = tracker.process(img, 0);
  const auto round = targets.apply(
      tracker, at(img, 0), r.targets,
      {{{100, 150, 40, 80}, 0.9f}, {{100, 50, 40, 80}, 0.9f}, {{540, 150, 40, 80}, 0.9f}});
  ASSERT_EQ(round.started.size(), 1u);
  EXPECT_EQ(tracker.target_ids().size(), 1u);
}

// The caller's last word (its budget of targets) is kept.
TEST(AutoTargets, ACallerThatRefusesAStartIsObeyed) {
  const SyntheticScene scene(SyntheticSceneParams{});
  StreamTracker tracker(TrackerParams::variant("full"), ncc());
  AutoTargets targets;
  const cv::Mat img = scene.frame(0);
  const FrameResult r = tracker.process(img, 0);
  int asked = 0;
  const auto round = targets.apply(tracker, at(img, 0), r.targets, detections(scene.truth(0)),
                                   [&](const ScoredBox&) { return ++asked == 1; });
  EXPECT_EQ(asked, int(scene.truth(0).size()));
  EXPECT_EQ(round.started.size(), 1u);
}

// A target is confirmed only by its own class; rounds that see nothing of
// its class do not count against it; a target somebody else gave is never
// ended "not seen".
TEST(AutoTargets, OnlyItsClassConfirmsATargetAndOnlyItsClassSeenEndsIt) {
  SyntheticSceneParams sp;
  sp.pan_px = 0;
  const SyntheticScene scene(sp);
  StreamTracker tracker(TrackerParams::variant("full"), ncc());
  AutoTargets targets(three_rounds());
  cv::Mat img = scene.frame(0);
  FrameResult r = tracker.process(img, 0);
  const std::vector<Box> truth = scene.truth(0);
  ASSERT_GE(truth.size(), 3u);
  // Object 0 starts as class 1; object 1 is given (a user's box).
  auto round = targets.apply(tracker, at(img, 0), r.targets, {{truth[0], 0.9f, 1}});
  ASSERT_EQ(round.started.size(), 1u);
  const int cls1 = round.started[0].id;
  EXPECT_EQ(targets.class_of(cls1), 1);
  const int given = tracker.add_target(img, truth[1], 0);
  EXPECT_EQ(targets.class_of(given), -1);
  std::vector<std::pair<int, std::string>> ended;
  for (int f = 1; f <= 35; ++f) {
    img = scene.frame(f);
    r = tracker.process(img, f);
    if (f % 5 != 0)
      continue;
    // Up to frame 20 nothing of class 1 is seen at all (only a class-2
    // detection on object 0): no round counts. From 25 on, class 1 is
    // seen elsewhere (object 2), never on object 0: rounds 25, 30 and 35
    // count, and it ends on the third.
    std::vector<ScoredBox> seen{{scene.truth(f)[0], 0.9f, 2}};
    if (f >= 25)
      seen.push_back({scene.truth(f)[2], 0.9f, 1});
    round = targets.apply(tracker, at(img, f), r.targets, seen);
    for (const auto& e : round.ended) {
      ended.push_back(e);
      EXPECT_EQ(f, 35) << "ended '" << e.second << "' at frame " << f;
    }
  }
  ASSERT_EQ(ended.size(), 1u);
  EXPECT_EQ(ended[0].first, cls1);
  EXPECT_EQ(ended[0].second, "not seen");
  const std::vector<int> ids = tracker.target_ids();
  EXPECT_NE(std::find(ids.begin(), ids.end(), given), ids.end()) << "a given target was ended";
}

// With reacquire_s, a track that ended "not seen" and is detected again
// soon after, where it was, starts again under its old id; without it, a
// new id.
TEST(AutoTargets, ATrackFoundAgainByItsAppearanceKeepsItsId) {
  SyntheticSceneParams sp;
  sp.pan_px = 0;
  sp.shake_px = 0;
  sp.target_speed = 1;
  const SyntheticScene scene(sp);
  for (const double reacquire_s : {0.0, 2.0}) {
    AutoTargetParams p = three_rounds();
    p.reacquire_s = reacquire_s;
    StreamTracker tracker(TrackerParams::variant("full"), ncc());
    AutoTargets targets(p);
    int first = 0, again = 0;
    bool ended = false, found_again = false;
    for (int f = 0; f <= 30; f += 1) {
      const cv::Mat img = scene.frame(f);
      const FrameResult r = tracker.process(img, f);
      if (f % 5 != 0)
        continue;
      // Object 0 unseen by the detector on rounds 5 to 15 (it ends on 15),
      // seen again from 20; the others always.
      std::vector<ScoredBox> seen;
      const std::vector<Box> truth = scene.truth(f);
      for (size_t i = 0; i < truth.size(); ++i)
        if (i != 0 || f < 5 || f >= 20)
          seen.push_back({truth[i], 0.9f, 0});
      const auto round = targets.apply(tracker, at(img, f), r.targets, seen);
      for (const auto& e : round.ended)
        ended = ended || (e.first == first && e.second == "not seen");
      for (const StartedTarget& t : round.started) {
        if (f == 0 && iou(t.box, truth[0]) > 0.9)
          first = t.id;
        if (f > 0 && iou(t.box, truth[0]) > 0.5) {
          again = t.id;
          found_again = t.found_again;
        }
      }
    }
    ASSERT_NE(first, 0);
    EXPECT_TRUE(ended) << "reacquire_s " << reacquire_s;
    ASSERT_NE(again, 0) << "reacquire_s " << reacquire_s << ": object 0 got no track again";
    if (reacquire_s > 0) {
      EXPECT_EQ(again, first) << "found again under another id";
      EXPECT_TRUE(found_again);
    } else {
      EXPECT_NE(again, first);
      EXPECT_FALSE(found_again);
    }
  }
}

} // namespace
} // namespace motiontrack
