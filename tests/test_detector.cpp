#include "pipeline/detect/detector.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "pipeline/eval/sequence.h"
#include "pipeline/scene/synthetic_scene.h"
#include "tests/synthetic_footage.h"
#include "tests/test_support.h"

namespace motiontrack {
namespace {

// Tracks the first target of `frames` for 30 frames by searching around the
// last output, and expects IoU > 0.5 with the truth on every frame.
void expect_refinds_target(Detector& det, const std::function<cv::Mat(int)>& frame,
                           const std::function<Box(int)>& truth) {
  DetectorFrame f0 = DetectorFrame::from(frame(0));
  const auto tmpl = det.make_template(f0, truth(0));
  Box last = truth(0);
  for (int i = 1; i <= 30; ++i) {
    const DetectorFrame f = DetectorFrame::from(frame(i));
    SearchRequest q;
    q.centre = q.window_centre = last.centre();
    q.prior = {last.w, last.h};
    const Detection d = det.detect(f, *tmpl, q);
    EXPECT_GT(iou(d.box, truth(i)), 0.5) << "frame " << i;
    EXPECT_GE(d.confidence, 0.0);
    EXPECT_LE(d.confidence, 1.0);
    last = d.box;
  }
}

// NanoTrack on footage: the synthetic scene, and a real clip when present.
void expect_nanotrack_refinds(DetectorKind kind, const std::string& footage) {
  MT_REQUIRE_MODEL(models, to_string(kind));
  const eval::Sequence seq = eval::load_sequence(test::footage_dir(footage, 1, 31));
  DetectorParams p;
  p.kind = kind;
  p.model_dir = models;
  auto det = Detector::create(p);
  EXPECT_EQ(det->name(), to_string(kind));
  expect_refinds_target(
      *det, [&](int i) { return seq.load_frame(i); }, [&](int i) { return *seq.truth.at(1)[i]; });
}

class NanoTrackV2On : public ::testing::TestWithParam<std::string> {};
TEST_P(NanoTrackV2On, RefindsTarget) {
  expect_nanotrack_refinds(DetectorKind::NanoTrackV2, GetParam());
}
MT_FOOTAGE_SUITE(NanoTrackV2On, "vot_car1");

class NanoTrackV3On : public ::testing::TestWithParam<std::string> {};
TEST_P(NanoTrackV3On, RefindsTarget) {
  expect_nanotrack_refinds(DetectorKind::NanoTrackV3, GetParam());
}
MT_FOOTAGE_SUITE(NanoTrackV3On, "otb_crossing");

TEST(Detector, NccRefindsTargetInSyntheticScene) {
  SyntheticSceneParams sp;
  sp.targets = 2;
  const SyntheticScene scene(sp);
  DetectorParams p;
  p.kind = DetectorKind::Ncc;
  auto det = Detector::create(p);
  expect_refinds_target(
      *det, [&](int i) { return scene.frame(i); }, [&](int i) { return scene.truth(i)[0]; });
}

// Detector::create() on `dir` must throw, naming every part in `expected`.
void expect_create_error(const std::filesystem::path& dir,
                         const std::vector<std::string>& expected) {
  DetectorParams p;
  p.model_dir = dir.string();
  try {
    Detector::create(p);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    for (const auto& part : expected)
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(Detector, MissingModelFileIsNamed) {
  const auto dir = motiontrack::test::scratch_dir() / "motiontrack-test-nomodel";
  std::filesystem::create_directories(dir);
  expect_create_error(dir, {"backbone.onnx", "not found"});
}

TEST(Detector, CorruptModelFileIsNamed) {
  const auto dir = motiontrack::test::scratch_dir() / "motiontrack-test-corrupt";
  std::filesystem::create_directories(dir);
  for (const char* name : {"backbone.onnx", "head.onnx"}) {
    std::ofstream(dir / name) << "this is not an ONNX file";
  }
  expect_create_error(dir, {"cannot load model", "backbone.onnx"});
}

TEST(Detector, UnknownKindAndBackendAreRefused) {
  EXPECT_THROW(parse_detector_kind("siamrpn"), std::invalid_argument);
  EXPECT_EQ(parse_detector_kind("nanotrack-v3"), DetectorKind::NanoTrackV3);
  MT_REQUIRE_MODEL(models, "nanotrack-v2");
  DetectorParams p;
  p.model_dir = models;
  p.backend = "tpu";
  EXPECT_THROW(Detector::create(p), std::runtime_error);
}

} // namespace
} // namespace motiontrack
