// Masks inside a box: GrabCut finds a disc on a textured background, falls
// back to the box when it cannot, and the COCO RLE of the wire round-trips.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/mask_segmenter.h"
#include "server/dds_bridge.h"

namespace motiontrack {

namespace {
cv::Mat textured(cv::Size size, uint64_t seed) {
  cv::Mat img(size, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(img, cv::RNG::UNIFORM, cv::Scalar(0, 80, 0), cv::Scalar(90, 200, 90));
  cv::GaussianBlur(img, img, {5, 5}, 1.5);
  return img;
}
} // namespace

TEST(MaskSegmenter, FindsADiscInsideItsBox) {
  cv::Mat img = textured({320, 240}, 3);
  cv::circle(img, {160, 120}, 40, cv::Scalar(30, 30, 230), cv::FILLED);
  const Box box{115, 75, 90, 90};
  const cv::Mat mask = segment_in_box(img, box);
  ASSERT_EQ(mask.size(), cv::Size(90, 90));
  cv::Mat truth(mask.size(), CV_8U, cv::Scalar(0));
  cv::circle(truth, {45, 45}, 40, cv::Scalar(255), cv::FILLED);
  const double inter = cv::countNonZero(mask & truth), uni = cv::countNonZero(mask | truth);
  EXPECT_GT(inter / uni, 0.85) << "mask IoU with the disc";
  // The box alone would score pi r^2 / (2r+10)^2 ≈ 0.62.
}

TEST(MaskSegmenter, FallsBackToTheBoxWhenNothingStandsOut) {
  const cv::Mat img(240, 320, CV_8UC3, cv::Scalar(90, 90, 90));
  const cv::Mat mask = segment_in_box(img, Box{100, 80, 60, 50});
  ASSERT_EQ(mask.size(), cv::Size(60, 50));
  EXPECT_EQ(cv::countNonZero(mask), 60 * 50);
}

TEST(MaskSegmenter, EmptyForAnEmptyOrOutsideBox) {
  const cv::Mat img = textured({100, 100}, 1);
  EXPECT_TRUE(segment_in_box(img, Box{10, 10, 0, 5}).empty());
  EXPECT_TRUE(segment_in_box(img, Box{200, 200, 20, 20}).empty());
}

TEST(MaskRle, RoundTripsInColumnMajorOrderStartingWithZeros) {
  cv::Mat m(3, 4, CV_8U, cv::Scalar(0));
  m.at<uchar>(0, 0) = 255; // column 0: 1,0,0
  m.at<uchar>(1, 2) = 255; // column 2: 0,1,0
  m.at<uchar>(2, 2) = 255; //           0,1,1
  const auto counts = rle_encode(m);
  // column-major: 1 0 0 | 0 0 0 | 0 1 1 | 0 0 0 → runs 0,1,6,2,3
  EXPECT_EQ(counts, (std::vector<uint32_t>{0, 1, 6, 2, 3}));
  const cv::Mat back = rle_decode(counts, 4, 3);
  EXPECT_EQ(cv::countNonZero(back != m), 0);
}

} // namespace motiontrack
