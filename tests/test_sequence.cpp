#include "pipeline/eval/sequence.h"

#include <filesystem>
#include <fstream>

#include "tests/test_support.h"
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace motiontrack::eval {
namespace {

namespace fs = std::filesystem;

// A fresh folder with `frames` small PNG frames and the given ground truth.
class SequenceFolder : public ::testing::Test {
protected:
  void SetUp() override {
    dir_ = motiontrack::test::scratch_dir() /
           ("motiontrack-seq-" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  void write_frames(int n) {
    for (int i = 1; i <= n; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "%08d.png", i);
      cv::imwrite((dir_ / name).string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(i, 2 * i, 3 * i)));
    }
  }
  void write(const std::string& file, const std::string& text) {
    std::ofstream(dir_ / file) << text;
  }
  std::string error() {
    try {
      load_sequence(dir_.string());
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

TEST_F(SequenceFolder, LoadsSingleTargetSequence) {
  write_frames(3);
  write("groundtruth.txt", "1,2,10,12\n2,3,10,12\n3,4,10.5,12\n");
  const Sequence s = load_sequence(dir_.string());
  EXPECT_EQ(s.frames.size(), 3u);
  EXPECT_EQ(s.frame_size, cv::Size(64, 48));
  EXPECT_FALSE(s.multi_target);
  EXPECT_DOUBLE_EQ(s.truth.at(1)[2]->w, 10.5);
}

TEST_F(SequenceFolder, OutOfViewRowsAreUnannotatedFrames) {
  write_frames(4);
  write("groundtruth.txt", "1,2,10,12\nNaN,NaN,NaN,NaN\n nan, nan ,NAN,nan\n3,4,10,12\n");
  const Sequence s = load_sequence(dir_.string());
  ASSERT_EQ(s.truth.at(1).size(), 4u);
  EXPECT_TRUE(s.truth.at(1)[0].has_value());
  EXPECT_FALSE(s.truth.at(1)[1].has_value());
  EXPECT_FALSE(s.truth.at(1)[2].has_value());
  EXPECT_DOUBLE_EQ(s.truth.at(1)[3]->x, 3);
}

TEST_F(SequenceFolder, ATargetOutOfViewEverywhereIsRefused) {
  write_frames(2);
  write("groundtruth.txt", "NaN,NaN,NaN,NaN\nNaN,NaN,NaN,NaN\n");
  EXPECT_NE(error().find("out of view on every frame"), std::string::npos) << error();
}

TEST_F(SequenceFolder, APartlyNanRowIsMalformed) {
  write_frames(1);
  write("groundtruth.txt", "1,NaN,10,12\n");
  EXPECT_NE(error().find("groundtruth.txt:1"), std::string::npos) << error();
}

TEST_F(SequenceFolder, LoadsMotClipWithGaps) {
  write_frames(3);
  write("gt.txt", "1,4,1,1,10,10,1,1,-1\n3,4,2,2,10,10,1,1,-1\n2,9,5,5,8,8,1,1,-1\n");
  const Sequence s = load_sequence(dir_.string());
  EXPECT_TRUE(s.multi_target);
  ASSERT_EQ(s.truth.size(), 2u);
  EXPECT_TRUE(s.truth.at(4)[0].has_value());
  EXPECT_FALSE(s.truth.at(4)[1].has_value());
  EXPECT_TRUE(s.truth.at(9)[1].has_value());
}

TEST_F(SequenceFolder, LineCountMismatchIsNamed) {
  write_frames(3);
  write("groundtruth.txt", "1,2,10,12\n2,3,10,12\n");
  const std::string e = error();
  EXPECT_NE(e.find("groundtruth.txt"), std::string::npos) << e;
  EXPECT_NE(e.find("2 boxes for 3 frames"), std::string::npos) << e;
}

TEST_F(SequenceFolder, MalformedLineIsNamedWithItsNumber) {
  write_frames(3);
  write("groundtruth.txt", "1,2,10,12\n2,3,ten,12\n3,4,10,12\n");
  const std::string e = error();
  EXPECT_NE(e.find("groundtruth.txt:2"), std::string::npos) << e;
  EXPECT_NE(e.find("'ten'"), std::string::npos) << e;
}

TEST_F(SequenceFolder, WrongFieldCountIsRefused) {
  write_frames(1);
  write("groundtruth.txt", "1,2,10\n");
  EXPECT_NE(error().find("expected 4 numbers"), std::string::npos);
}

TEST_F(SequenceFolder, EmptyBoxIsRefused) {
  write_frames(2);
  write("groundtruth.txt", "1,2,10,12\n2,3,0,12\n");
  const std::string e = error();
  EXPECT_NE(e.find("groundtruth.txt:2"), std::string::npos) << e;
  EXPECT_NE(e.find("empty box"), std::string::npos) << e;
}

TEST_F(SequenceFolder, BoxOutsideImageIsRefused) {
  write_frames(2);
  write("groundtruth.txt", "1,2,10,12\n200,300,10,12\n");
  const std::string e = error();
  EXPECT_NE(e.find("groundtruth.txt:2"), std::string::npos) << e;
  EXPECT_NE(e.find("outside the 64x48 image"), std::string::npos) << e;
}

TEST_F(SequenceFolder, UnreadableFrameIsNamed) {
  write_frames(2);
  write("00000003.png", "not a png");
  write("groundtruth.txt", "1,2,10,12\n2,3,10,12\n3,4,10,12\n");
  const Sequence s = load_sequence(dir_.string());
  try {
    s.load_frame(2);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("00000003.png"), std::string::npos) << e.what();
  }
}

TEST_F(SequenceFolder, NoFramesOrNoGroundTruthIsRefused) {
  EXPECT_NE(error().find("no .jpg or .png frames"), std::string::npos);
  write_frames(1);
  EXPECT_NE(error().find("no groundtruth.txt"), std::string::npos);
}

} // namespace
} // namespace motiontrack::eval
