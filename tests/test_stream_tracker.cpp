#include "pipeline/stream_tracker.h"

#include <gtest/gtest.h>

#include "pipeline/synthetic_scene.h"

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
