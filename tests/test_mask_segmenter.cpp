// Masks inside a box: both methods (the colour classifier, GrabCut) find a
// disc on a textured background and fall back to the box when nothing
// stands out; the fast downscale maps pixels as one resize would; the COCO
// RLE of the wire round-trips.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/common/downscale.h"
#include "pipeline/mask/mask_segmenter.h"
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

class MaskMethodIs : public ::testing::TestWithParam<MaskMethod> {
protected:
  MaskParams params() const {
    MaskParams p;
    p.method = GetParam();
    return p;
  }
};

TEST_P(MaskMethodIs, FindsADiscInsideItsBox) {
  cv::Mat img = textured({320, 240}, 3);
  cv::circle(img, {160, 120}, 40, cv::Scalar(30, 30, 230), cv::FILLED);
  const Box box{115, 75, 90, 90};
  const cv::Mat mask = segment_in_box(img, box, params());
  ASSERT_EQ(mask.size(), cv::Size(90, 90));
  cv::Mat truth(mask.size(), CV_8U, cv::Scalar(0));
  cv::circle(truth, {45, 45}, 40, cv::Scalar(255), cv::FILLED);
  const double inter = cv::countNonZero(mask & truth), uni = cv::countNonZero(mask | truth);
  EXPECT_GT(inter / uni, 0.85) << "mask IoU with the disc";
  // The box alone would score pi r^2 / (2r+10)^2 ≈ 0.62.
}

TEST_P(MaskMethodIs, FallsBackToTheBoxWhenNothingStandsOut) {
  for (const cv::Mat& img :
       {cv::Mat(240, 320, CV_8UC3, cv::Scalar(90, 90, 90)), textured({320, 240}, 5)}) {
    const cv::Mat mask = segment_in_box(img, Box{100, 80, 60, 50}, params());
    ASSERT_EQ(mask.size(), cv::Size(60, 50));
    EXPECT_EQ(cv::countNonZero(mask), 60 * 50);
  }
}

TEST_P(MaskMethodIs, EmptyForAnEmptyOrOutsideBox) {
  const cv::Mat img = textured({100, 100}, 1);
  EXPECT_TRUE(segment_in_box(img, Box{10, 10, 0, 5}, params()).empty());
  EXPECT_TRUE(segment_in_box(img, Box{200, 200, 20, 20}, params()).empty());
}

// A box partly outside the frame: the mask covers the box, the outside
// part empty.
TEST_P(MaskMethodIs, ABoxOverTheFramesEdgeGetsAMaskOfItsSize) {
  cv::Mat img = textured({320, 240}, 7);
  cv::circle(img, {300, 120}, 30, cv::Scalar(30, 30, 230), cv::FILLED);
  const cv::Mat mask = segment_in_box(img, Box{260, 80, 90, 80}, params());
  ASSERT_EQ(mask.size(), cv::Size(90, 80));
  EXPECT_EQ(cv::countNonZero(mask.colRange(60, 90)), 0);
  EXPECT_GT(cv::countNonZero(mask), 0);
}

INSTANTIATE_TEST_SUITE_P(Methods, MaskMethodIs,
                         ::testing::Values(MaskMethod::Colour, MaskMethod::GrabCut),
                         [](const auto& info) {
                           return std::string(mask_method_name(info.param));
                         });

TEST(MaskSegmenter, MethodNamesRoundTripAndAnUnknownOneIsRefused) {
  for (const MaskMethod m : {MaskMethod::Colour, MaskMethod::GrabCut})
    EXPECT_EQ(parse_mask_method(mask_method_name(m)), m);
  EXPECT_THROW(parse_mask_method("magic"), std::invalid_argument);
}

// The fast downscale: a small bright square lands where scale puts it, and
// the image is the low-pass one INTER_AREA gives, within a few grey levels.
TEST(Downscale, MapsPixelsByTheScaleAndKeepsTheLowPass) {
  for (const cv::Size size : {cv::Size(854, 480), cv::Size(1210, 681), cv::Size(640, 480)}) {
    cv::Mat img(size, CV_8U, cv::Scalar(0));
    img(cv::Rect(400, 300, 8, 8)).setTo(255);
    const double scale = 256.0 / size.width;
    cv::Mat fast, area;
    downscale(img, fast, scale);
    cv::resize(img, area, cv::Size(), scale, scale, cv::INTER_AREA);
    EXPECT_LE(std::abs(fast.cols - area.cols), 1) << size;
    EXPECT_LE(std::abs(fast.rows - area.rows), 1) << size;
    const cv::Moments m = cv::moments(fast, false);
    EXPECT_NEAR(m.m10 / m.m00, (404 + 0.5) * scale - 0.5, 0.3) << size;
    EXPECT_NEAR(m.m01 / m.m00, (304 + 0.5) * scale - 0.5, 0.3) << size;
    const cv::Mat textured_img = textured(size, 9);
    cv::Mat t_fast, t_area, grey;
    cv::cvtColor(textured_img, grey, cv::COLOR_BGR2GRAY);
    downscale(grey, t_fast, scale);
    cv::resize(grey, t_area, cv::Size(), scale, scale, cv::INTER_AREA);
    const cv::Rect common({}, cv::Size(std::min(t_fast.cols, t_area.cols) - 1,
                                       std::min(t_fast.rows, t_area.rows) - 1));
    EXPECT_LT(cv::norm(t_fast(common), t_area(common), cv::NORM_L1) / double(common.area()), 4.0)
        << size;
  }
  cv::Mat small(10, 10, CV_8UC3, cv::Scalar(1, 2, 3)), out;
  downscale(small, out, 1.0);
  EXPECT_EQ(out.data, small.data) << "scale 1: no copy";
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
