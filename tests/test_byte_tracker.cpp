// The detector-only tracker (ByteTrack's association) on hand-made
// detections: ids kept while boxes move, a weak detection keeping a track
// but never starting one, a short gap bridged and a long one ending the
// track, a new object confirmed on its second frame, coasting between
// detections.
#include <gtest/gtest.h>

#include "pipeline/track/byte_tracker.h"

namespace motiontrack {
namespace {

// An object of 40 x 80 px moving 3 px a frame right (a) or left (b).
ScoredBox object(int frame, bool right, float score = 0.9f) {
  const double x = right ? 100 + 3 * frame : 400 - 3 * frame;
  return {{x, 100, 40, 80}, score};
}

const ByteTrackOutput* find(const std::vector<ByteTrackOutput>& out, int id) {
  for (const ByteTrackOutput& o : out)
    if (o.id == id)
      return &o;
  return nullptr;
}

TEST(ByteTracker, TwoMovingObjectsKeepTheirIds) {
  ByteTracker t;
  for (int f = 0; f < 50; ++f) {
    const auto out = t.update({object(f, true), object(f, false)});
    ASSERT_EQ(out.size(), 2u) << f;
    const ByteTrackOutput* a = find(out, 1);
    const ByteTrackOutput* b = find(out, 2);
    ASSERT_TRUE(a && b) << f;
    EXPECT_GT(iou(a->box, object(f, true).box), 0.9) << f;
    EXPECT_GT(iou(b->box, object(f, false).box), 0.9) << f;
  }
}

TEST(ByteTracker, AWeakDetectionKeepsATrackButStartsNone) {
  ByteTracker t;
  for (int f = 0; f < 5; ++f)
    t.update({object(f, true)});
  // Half hidden: the detector is unsure, and a weak stray box appears.
  for (int f = 5; f < 10; ++f) {
    const auto out = t.update({object(f, true, 0.3f), {{600, 300, 40, 80}, 0.3f}});
    ASSERT_EQ(out.size(), 1u) << f;
    EXPECT_EQ(out[0].id, 1);
  }
  EXPECT_TRUE(t.update({{{600, 300, 40, 80}, 0.3f}}).empty()); // never a track of its own
}

TEST(ByteTracker, AShortGapIsBridgedAndALongOneEndsTheTrack) {
  ByteTrackParams p;
  p.max_lost_frames = 20;
  ByteTracker t(p);
  for (int f = 0; f < 10; ++f)
    t.update({object(f, true)});
  for (int f = 10; f < 15; ++f) // gone for 5 frames: lost, not ended
    EXPECT_TRUE(t.update({}).empty());
  auto out = t.update({object(15, true)});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].id, 1);      // found again where its motion carried it
  for (int f = 16; f < 46; ++f) // gone for 30 frames: ended
    t.update({});
  t.update({object(46, true)});
  out = t.update({object(47, true)});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].id, 2); // a new track; ids are never reused
}

TEST(ByteTracker, ANewObjectIsConfirmedOnItsSecondFrame) {
  ByteTracker t;
  t.update({object(0, true)});
  auto out = t.update({object(1, true), object(1, false)});
  EXPECT_EQ(out.size(), 1u); // the newcomer is tentative
  out = t.update({object(2, true), object(2, false)});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(find(out, 2));
  // A box seen on one frame only never becomes a track.
  t.update({object(3, true), object(3, false), {{700, 400, 30, 30}, 0.9f}});
  out = t.update({object(4, true), object(4, false)});
  EXPECT_EQ(out.size(), 2u);
  EXPECT_FALSE(find(out, 3));
}

TEST(ByteTracker, BetweenDetectionsTracksCoastOnTheirMotion) {
  ByteTracker t;
  for (int f = 0; f < 20; ++f)
    t.update({object(f, true)});
  for (int f = 20; f < 24; ++f) {
    const auto out = t.coast();
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].id, 1);
    EXPECT_NEAR(out[0].box.x, object(f, true).box.x, 1.5) << f; // 3 px a frame, predicted
  }
  const auto out = t.update({object(24, true)});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].id, 1);
}

} // namespace
} // namespace motiontrack
