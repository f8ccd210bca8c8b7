// The one tracking loop: footage (synthetic, and real clips when present) through the real
// LivePipeline (folder source, backpressure, every stage on its own thread, 1 and 3 detection
// workers) gives the same boxes on every frame as the evaluator's path (StreamTracker::process on
// one thread). This is what makes the evaluator's figures the server's.
#include "pipeline/eval/replay.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "tests/synthetic_footage.h"

namespace motiontrack::eval {
namespace {

DetectorParams detector_params() {
  DetectorParams d;
  const std::string model = test::model_dir("nanotrack-v2");
  if (!model.empty()) {
    d.kind = DetectorKind::NanoTrackV2;
    d.model_dir = model;
  } else {
    d.kind = DetectorKind::Ncc;
  }
  return d;
}

void expect_same_boxes_on_both_paths(const Sequence& seq, const TrackerParams& tp) {
  const DetectorParams dp = detector_params();
  const Replay offline = replay_offline(seq, tp, Detector::create(dp));
  ASSERT_EQ(offline.boxes.size(), seq.frames.size());
  for (const int workers : {1, 3}) {
    const Replay live = replay_live(seq, tp, dp, workers);
    const ReplayDiff d = compare_replays(offline, live);
    EXPECT_EQ(d.mismatched, 0) << seq.name << ", " << workers << " worker(s)";
    EXPECT_LE(d.max_px, 1e-3) << seq.name << ", " << workers << " worker(s)";
    const ReplayScore a = score_replay(seq, offline), b = score_replay(seq, live);
    EXPECT_EQ(a.target_frames, b.target_frames);
    EXPECT_NEAR(a.mean_iou, b.mean_iou, 1e-6);
  }
  // Not a vacuous agreement: the tracker follows its targets.
  EXPECT_GT(score_replay(seq, offline).mean_iou, 0.3) << seq.name;
}

// One target under a shaking, panning camera: the synthetic scene, and
// vot_book (a hand-held camera) when present. Every stage of MD acts.
class ReplayOneTarget : public ::testing::TestWithParam<std::string> {};
TEST_P(ReplayOneTarget, LiveAndOfflinePathsAgree) {
  const Sequence seq = load_sequence(test::footage_dir(GetParam(), 1, 60));
  expect_same_boxes_on_both_paths(seq, TrackerParams::variant("full"));
}
MT_FOOTAGE_SUITE(ReplayOneTarget, "vot_book");

// Several targets at once: the other-target discount, shared camera motion
// and the k−2 background mask all act. The synthetic scene's four targets,
// and the crowd clip when present.
std::vector<std::string> crowd_footage() {
  std::vector<std::string> names{test::kSynthetic};
  const std::string data = resolve_data_dir();
  if (!data.empty() &&
      std::filesystem::is_directory(std::filesystem::path(data) / "multi" / "tud_stadtmitte_a"))
    names.push_back("tud_stadtmitte_a");
  return names;
}
class ReplayCrowd : public ::testing::TestWithParam<std::string> {};
TEST_P(ReplayCrowd, LiveAndOfflinePathsAgree) {
  const std::string dir =
      GetParam() == test::kSynthetic
          ? test::synthetic_footage(4, 60)
          : (std::filesystem::path(resolve_data_dir()) / "multi" / GetParam()).string();
  const Sequence seq = load_sequence(dir);
  ASSERT_TRUE(seq.multi_target);
  expect_same_boxes_on_both_paths(seq, TrackerParams::variant("full"));
}
MT_FOOTAGE_SUITE_OF(ReplayCrowd, crowd_footage());

TEST(Replay, RefusesASequenceWithNoTargetOnItsFirstFrame) {
  Sequence seq;
  seq.name = "empty";
  seq.frames = {"/nonexistent/00000001.jpg"};
  seq.truth[1] = {std::nullopt};
  EXPECT_THROW(replay_offline(seq, TrackerParams{},
                              Detector::create(DetectorParams{DetectorKind::Ncc, {}, "cpu"})),
               std::runtime_error);
}

} // namespace
} // namespace motiontrack::eval
