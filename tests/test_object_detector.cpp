// The object detector (YOLOX-nano): the letterbox and the decoding against
// hand-worked cases, the XNNPACK backend against OpenCV DNN (the
// reference) on the same frame, and the people of the real crowd clip.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/detect/object_detector.h"
#include "pipeline/detect/onnx/xnnpack_program.h"
#include "pipeline/eval/sequence.h"
#include "tests/test_support.h"

namespace motiontrack {
namespace {

namespace fs = std::filesystem;

const fs::path kYolox = fs::path(MOTIONTRACK_SOURCE_DIR) / "models" / "yolox-nano";
constexpr size_t kCells = 52 * 52 + 26 * 26 + 13 * 13; // a 416 x 416 input
constexpr size_t kClasses = 80, kRow = 5 + kClasses;

TEST(Letterbox, AFrameIsScaledIntoTheTopLeftAndTheRestIsGrey) {
  cv::Mat frame(480, 640, CV_8UC3, cv::Scalar(10, 20, 30));
  cv::Mat input(416, 416, CV_32FC3);
  const Letterbox lb = letterbox(frame, input);
  EXPECT_DOUBLE_EQ(lb.scale, 0.65);
  EXPECT_EQ(lb.frame, frame.size());
  EXPECT_EQ(input.at<cv::Vec3f>(0, 0), cv::Vec3f(10, 20, 30));      // BGR, 0..255
  EXPECT_EQ(input.at<cv::Vec3f>(311, 415), cv::Vec3f(10, 20, 30));  // 480 x 0.65 = 312 rows
  EXPECT_EQ(input.at<cv::Vec3f>(312, 0), cv::Vec3f(114, 114, 114)); // below: grey
  cv::Mat wrong(416, 416, CV_8UC3);
  EXPECT_THROW(letterbox(frame, wrong), std::invalid_argument);
}

// A raw output with every cell empty but those set by the test.
std::vector<float> empty_output() {
  return std::vector<float>(kCells * kRow, 0.0f);
}

// Cell (gx, gy) of the stride-16 grid, which follows the 52 x 52 of stride 8.
float* cell16(std::vector<float>& raw, int gx, int gy) {
  return raw.data() + (52 * 52 + size_t(gy) * 26 + size_t(gx)) * kRow;
}

TEST(DecodeYolox, ACellDecodesToItsBoxInFramePixels) {
  std::vector<float> raw = empty_output();
  float* c = cell16(raw, 10, 5);
  c[0] = 0.5f, c[1] = 0.25f;                     // centre (10.5, 5.25) cells
  c[2] = std::log(4.0f), c[3] = std::log(8.0f);  // 4 x 8 cells
  c[4] = 0.9f, c[5 + 0] = 0.5f, c[5 + 2] = 0.8f; // objectness; person 0.5, car 0.8
  const Letterbox lb{0.5, 416, cv::Size(832, 832)};
  const auto d = decode_yolox(raw.data(), kCells, kClasses, lb, 0.3f, 0.45f);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].class_id, 2); // the cell's best class only
  EXPECT_FLOAT_EQ(d[0].score, 0.9f * 0.8f);
  // Centre 168 x 84 px in the input, 64 x 128 px: twice that in the frame.
  EXPECT_NEAR(d[0].box.cx(), 336, 1e-3);
  EXPECT_NEAR(d[0].box.cy(), 168, 1e-3);
  EXPECT_NEAR(d[0].box.w, 128, 1e-3);
  EXPECT_NEAR(d[0].box.h, 256, 1e-3);
  EXPECT_TRUE(decode_yolox(raw.data(), kCells, kClasses, lb, 0.8f, 0.45f).empty());
  EXPECT_THROW(decode_yolox(raw.data(), kCells - 1, kClasses, lb, 0.3f, 0.45f),
               std::invalid_argument);
}

TEST(DecodeYolox, BoxesAreClippedToTheFrameAndNanRowsDropped) {
  std::vector<float> raw = empty_output();
  float* edge = cell16(raw, 0, 0); // a box reaching out of the top-left corner
  edge[2] = edge[3] = std::log(4.0f), edge[4] = 1, edge[5] = 1;
  float* nan = cell16(raw, 20, 20);
  nan[0] = std::numeric_limits<float>::quiet_NaN(), nan[4] = nan[5] = 1;
  float* garbage = cell16(raw, 5, 20);
  garbage[4] = std::numeric_limits<float>::quiet_NaN(), garbage[5] = 1;
  const Letterbox lb{1.0, 416, cv::Size(416, 416)};
  const auto d = decode_yolox(raw.data(), kCells, kClasses, lb, 0.3f, 0.45f);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].box.x, 0);
  EXPECT_EQ(d[0].box.y, 0);
  EXPECT_NEAR(d[0].box.w, 32, 1e-3); // centre 0, width 64 px: the half inside the frame
  EXPECT_NEAR(d[0].box.h, 32, 1e-3);
}

TEST(SuppressOverlaps, AnOverlapGoesOnlyWithinItsClass) {
  const Box a{0, 0, 100, 100}, b{10, 0, 100, 100}, far{300, 0, 100, 100};
  const auto kept =
      suppress_overlaps({{a, 0, 0.6f}, {b, 0, 0.9f}, {a, 2, 0.5f}, {far, 0, 0.4f}}, 0.45f);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept[0].box.x, 10); // the best of the two overlapping people
  EXPECT_EQ(kept[1].class_id, 2);
  EXPECT_EQ(kept[2].box.x, 300);
}

TEST(ClassNames, TheShippedListIsCocosEighty) {
  const auto names = read_class_names((kYolox / "coco.names").string());
  ASSERT_EQ(names.size(), kClasses);
  EXPECT_EQ(names[0], "person");
  EXPECT_EQ(names[2], "car");
  EXPECT_EQ(names.back(), "toothbrush");
}

TEST(ClassNames, AListWithABadNameIsRefusedNamingItsLine) {
  const std::string file = test::scratch("names.txt");
  std::ofstream(file) << "person\n\x1b[31mred\n";
  try {
    read_class_names(file);
    FAIL() << "accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(file + ":2:"), std::string::npos) << e.what();
  }
  std::ofstream(file) << "";
  EXPECT_THROW(read_class_names(file), std::runtime_error);
  EXPECT_THROW(read_class_names(test::scratch("none.txt")), std::runtime_error);
}

// A real frame when the crowd clip is there, else a textured one.
cv::Mat test_frame() {
  const std::string data = resolve_data_dir();
  const fs::path clip = fs::path(data) / "multi" / "tud_stadtmitte_a";
  if (!data.empty() && fs::is_directory(clip))
    return eval::load_sequence(clip.string()).load_frame(0);
  cv::Mat frame(480, 640, CV_8UC3);
  cv::randu(frame, 0, 255);
  cv::GaussianBlur(frame, frame, cv::Size(9, 9), 3);
  return frame;
}

TEST(YoloxBackends, XnnpackAgreesWithOpenCvDnn) {
  std::string why;
  ASSERT_TRUE(xnnpack_available(&why)) << why;
  ObjectDetectorParams p;
  p.model_dir = kYolox.string();
  p.backend = "xnnpack";
  const auto xnn = ObjectDetector::create(p);
  p.backend = "opencv";
  const auto ref = ObjectDetector::create(p);
  ASSERT_EQ(xnn->backend(), "xnnpack");
  ASSERT_EQ(ref->backend(), "opencv");
  ASSERT_EQ(xnn->input_side(), 416);
  ASSERT_EQ(xnn->cells(), kCells);

  const cv::Mat frame = test_frame();
  cv::Mat a = xnn->input(), b = ref->input();
  letterbox(frame, a);
  letterbox(frame, b);
  const float* ra = xnn->run();
  const float* rb = ref->run();
  // Max |a - b| relative to max |b|, over the box offsets (columns 0-3,
  // which pass through every convolution, each backend summing in its own
  // order) and over the scores.
  double diff[2] = {}, scale[2] = {1e-6, 1e-6};
  for (size_t i = 0; i < kCells * kRow; ++i) {
    const int k = i % kRow < 4 ? 0 : 1;
    diff[k] = std::max(diff[k], double(std::abs(ra[i] - rb[i])));
    scale[k] = std::max(scale[k], double(std::abs(rb[i])));
  }
  RecordProperty("box_offsets_relative_difference", std::to_string(diff[0] / scale[0]));
  RecordProperty("scores_relative_difference", std::to_string(diff[1] / scale[1]));
  EXPECT_LT(diff[0] / scale[0], 2e-4) << "box offsets: " << diff[0] << " of " << scale[0];
  EXPECT_LT(diff[1] / scale[1], 1e-4) << "scores: " << diff[1] << " of " << scale[1];

  const auto da = xnn->detect(frame), db = ref->detect(frame);
  ASSERT_EQ(da.size(), db.size());
  for (size_t i = 0; i < da.size(); ++i) {
    EXPECT_EQ(da[i].class_id, db[i].class_id) << i;
    EXPECT_NEAR(da[i].score, db[i].score, 1e-4) << i;
    EXPECT_NEAR(da[i].box.x, db[i].box.x, 0.05) << i;
    EXPECT_NEAR(da[i].box.y, db[i].box.y, 0.05) << i;
    EXPECT_NEAR(da[i].box.w, db[i].box.w, 0.05) << i;
    EXPECT_NEAR(da[i].box.h, db[i].box.h, 0.05) << i;
  }
}

// The crowd clip's first frame: most of its people found as people.
TEST(YoloxOnFootage, FindsThePeopleOfTheCrowdClip) {
  const std::string data = resolve_data_dir();
  const fs::path clip = fs::path(data) / "multi" / "tud_stadtmitte_a";
  if (data.empty() || !fs::is_directory(clip))
    GTEST_SKIP() << "the crowd clip is not here: set MOTIONTRACK_DATA";
  const eval::Sequence seq = eval::load_sequence(clip.string());
  ObjectDetectorParams p;
  p.model_dir = kYolox.string();
  const auto detector = ObjectDetector::create(p);
  const auto found = detector->detect(seq.load_frame(0));
  const int person = detector->class_id("person");
  size_t people = 0, matched = 0;
  for (const auto& [id, boxes] : seq.truth) {
    if (boxes.empty() || !boxes[0])
      continue;
    ++people;
    for (const ObjectDetection& d : found)
      if (d.class_id == person && iou(d.box, *boxes[0]) >= 0.5) {
        ++matched;
        break;
      }
  }
  RecordProperty("people", int(people));
  RecordProperty("matched", int(matched));
  EXPECT_GE(people, 5u);
  EXPECT_GE(double(matched), 0.7 * double(people)) << matched << " of " << people;
}

} // namespace
} // namespace motiontrack
