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

std::vector<ScoredBox> detections(const std::vector<Box>& boxes, float score = 0.9f) {
  std::vector<ScoredBox> out;
  for (const Box& b : boxes)
    out.push_back({b, score});
  return out;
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
        targets.apply(tracker, img, f, r.targets, detections(scene.truth(f)));
    if (f == 0) {
      EXPECT_EQ(round.started.size(), scene.truth(0).size());
      first = round.started;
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
  const auto round = targets.apply(tracker, img, 0, r.targets,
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
  AutoTargets targets;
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
    const auto round = targets.apply(tracker, img, f, r.targets, detections(seen));
    if (f == 0)
      started = round.started.front();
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
  const auto round = targets.end_departed(tracker, img.size(), {outside});
  ASSERT_EQ(round.ended.size(), 1u);
  EXPECT_EQ(round.ended[0].second, "left the frame");
  EXPECT_TRUE(tracker.target_ids().empty());
}

} // namespace
} // namespace motiontrack
