// A frame's mean colour (pipeline/common/channel_mean.h) is cv::mean's, to
// the bit: on random frames of the sizes cameras send, on a view that is
// not continuous, on sizes whose bytes are no multiple of the kernel's
// block, and at the extremes (all 255: no overflow).
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "pipeline/common/channel_mean.h"

using namespace motiontrack;

namespace {

void expect_as_opencv(const cv::Mat& m) {
  const cv::Scalar ours = bgr_mean(m), theirs = cv::mean(m);
  for (int c = 0; c < 4; ++c)
    EXPECT_EQ(ours[c], theirs[c]) << m.cols << "x" << m.rows << " channel " << c;
}

TEST(BgrMean, IsOpenCvsMeanToTheBit) {
  cv::RNG rng(7);
  for (const cv::Size size : {cv::Size(640, 480), cv::Size(1280, 720), cv::Size(1920, 1080),
                              cv::Size(1, 1), cv::Size(31, 3), cv::Size(33, 7)}) {
    cv::Mat m(size, CV_8UC3);
    rng.fill(m, cv::RNG::UNIFORM, 0, 256);
    expect_as_opencv(m);
  }
  cv::Mat big(1080, 1920, CV_8UC3, cv::Scalar(255, 255, 255));
  expect_as_opencv(big);
  cv::Mat frame(100, 200, CV_8UC3);
  rng.fill(frame, cv::RNG::UNIFORM, 0, 256);
  const cv::Mat view = frame(cv::Rect(3, 5, 101, 60));
  ASSERT_FALSE(view.isContinuous());
  expect_as_opencv(view);
}

TEST(BgrMean, OtherTypesAreCvMean) {
  cv::Mat grey(10, 10, CV_8UC1, cv::Scalar(9));
  EXPECT_EQ(bgr_mean(grey)[0], 9.0);
  cv::Mat f(4, 4, CV_32FC3, cv::Scalar(0.5, 1.5, 2.5));
  EXPECT_EQ(bgr_mean(f), cv::mean(f));
}

} // namespace
