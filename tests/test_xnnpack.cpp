// The XNNPACK converter: its host ops against hand-worked results, whole
// NanoTrack graphs against OpenCV DNN (the reference backend) on the same
// inputs, and graphs it must refuse, with the node and operator named.
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>

#include <Eigen/Core>
#include <gtest/gtest.h>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/common/cpu_features.h"
#include "pipeline/detect/detector.h"
#include "pipeline/detect/model_files.h"
#include "pipeline/detect/onnx/host_ops.h"
#include "pipeline/detect/onnx/matmul_kernels.h"
#include "pipeline/detect/onnx/onnx_graph.h"
#include "pipeline/detect/onnx/protobuf_wire.h"
#include "pipeline/detect/onnx/xnnpack_program.h"
#include "pipeline/eval/sequence.h"
#include "tests/synthetic_footage.h"
#include "tests/test_support.h"

using namespace motiontrack;

namespace {

const std::filesystem::path kModels = std::filesystem::path(MOTIONTRACK_SOURCE_DIR) / "models";

std::string file_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(HostOps, TransposeMatchesIndexArithmetic) {
  const host::Dims d{2, 3, 4};
  std::vector<float> in(24), out(24);
  for (size_t i = 0; i < in.size(); ++i)
    in[i] = float(i);
  host::transpose(in.data(), d, {2, 0, 1}, out.data()); // out [4, 2, 3]
  for (size_t a = 0; a < 2; ++a)
    for (size_t b = 0; b < 3; ++b)
      for (size_t c = 0; c < 4; ++c)
        EXPECT_EQ(out[(c * 2 + a) * 3 + b], in[(a * 3 + b) * 4 + c]);
}

TEST(HostOps, LayoutChangesAreInverse) {
  const host::Dims d{1, 3, 2, 5};
  std::vector<float> in(30), nhwc(30), back(30);
  for (size_t i = 0; i < in.size(); ++i)
    in[i] = float(i) * 0.5f;
  host::nchw_to_nhwc(in.data(), d, nhwc.data());
  EXPECT_EQ(nhwc[1], in[10]); // (h0, w0, c1) is channel 1's first pixel
  host::nhwc_to_nchw(nhwc.data(), d, back.data());
  EXPECT_EQ(back, in);
}

TEST(HostOps, TiledLayoutChangesMatchIndexArithmetic) {
  // Sizes on and off the 4- and 16-element tiles, NanoTrack's among them.
  for (const host::Dims& d : std::vector<host::Dims>{{1, 48, 16, 16},
                                                     {1, 96, 8, 8},
                                                     {2, 5, 3, 7},
                                                     {1, 1, 1, 1},
                                                     {1, 17, 1, 33},
                                                     {3, 4, 4, 1}}) {
    const size_t N = d[0], C = d[1], HW = d[2] * d[3];
    std::vector<float> in(host::elements(d)), nhwc(in.size()), back(in.size());
    for (size_t i = 0; i < in.size(); ++i)
      in[i] = float(i) + 0.25f;
    host::nchw_to_nhwc(in.data(), d, nhwc.data());
    for (size_t n = 0; n < N; ++n)
      for (size_t c = 0; c < C; ++c)
        for (size_t p = 0; p < HW; ++p)
          ASSERT_EQ(nhwc[(n * HW + p) * C + c], in[(n * C + c) * HW + p]) << C << "x" << HW;
    host::nhwc_to_nchw(nhwc.data(), d, back.data());
    ASSERT_EQ(back, in);
  }
  // Swapping the last two axes (the heads' Transpose), against the general
  // permutation's index arithmetic.
  for (const host::Dims& d : std::vector<host::Dims>{{1, 48, 64}, {2, 7, 19}, {3, 1, 5}, {4, 6}}) {
    std::vector<size_t> perm(d.size());
    for (size_t i = 0; i < d.size(); ++i)
      perm[i] = i;
    std::swap(perm[d.size() - 2], perm[d.size() - 1]);
    std::vector<float> in(host::elements(d)), out(in.size());
    for (size_t i = 0; i < in.size(); ++i)
      in[i] = float(i);
    host::transpose(in.data(), d, perm, out.data());
    const size_t rows = d[d.size() - 2], cols = d.back();
    for (size_t b = 0; b < in.size() / (rows * cols); ++b)
      for (size_t r = 0; r < rows; ++r)
        for (size_t c = 0; c < cols; ++c)
          ASSERT_EQ(out[(b * cols + c) * rows + r], in[(b * rows + r) * cols + c]);
  }
}

TEST(HostOps, MatMulBroadcastsTheBatch) {
  // a [2, 2, 3] times b [3, 2]: each batch times the same matrix.
  const std::vector<float> a{1, 2, 3, 4, 5, 6, -1, 0, 1, 2, 2, 2}, b{1, 0, 0, 1, 1, 1};
  std::vector<float> out(8);
  EXPECT_EQ(host::matmul_dims({2, 2, 3}, {3, 2}), (host::Dims{2, 2, 2}));
  host::matmul(a.data(), {2, 2, 3}, b.data(), {3, 2}, out.data());
  EXPECT_EQ(out, (std::vector<float>{4, 5, 10, 11, 0, 1, 4, 4}));
  EXPECT_THROW(host::matmul_dims({2, 3}, {2, 3}), std::invalid_argument);
}

TEST(HostOps, MatMulKernelGivesEigensSums) {
  if (!cpu_has_avx2())
    GTEST_SKIP() << "this CPU has no AVX2: host::matmul takes Eigen's product itself";
  using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  cv::RNG rng(5);
  struct Shape {
    size_t m, n, k;
    bool bitwise; // NanoTrack's correlations: Eigen's sums to the bit
  };
  for (const Shape& s : {Shape{64, 256, 48, true}, Shape{64, 256, 96, true},
                         Shape{64, 225, 48, false}, Shape{3, 7, 5, false}, Shape{33, 70, 51, false},
                         Shape{1, 1, 1, false}, Shape{5, 17, 300, false}}) {
    std::vector<float> a(s.m * s.k), b(s.k * s.n), got(s.m * s.n, std::nanf("")), want(s.m * s.n);
    for (float& v : a)
      v = rng.uniform(-3.0f, 3.0f);
    for (float& v : b)
      v = rng.uniform(-3.0f, 3.0f);
    host::matmul_detail::matmul_avx2(a.data(), b.data(), got.data(), s.m, s.n, s.k);
    Eigen::Map<Matrix> W(want.data(), Eigen::Index(s.m), Eigen::Index(s.n));
    W.noalias() = Eigen::Map<const Matrix>(a.data(), Eigen::Index(s.m), Eigen::Index(s.k)) *
                  Eigen::Map<const Matrix>(b.data(), Eigen::Index(s.k), Eigen::Index(s.n));
    if (s.bitwise) {
      EXPECT_EQ(0, std::memcmp(got.data(), want.data(), got.size() * sizeof(float)))
          << s.m << "x" << s.n << "x" << s.k;
      continue;
    }
    // Elsewhere Eigen may sum in another order: within float rounding of
    // the sum of |products|, about k * 9 * 2^-24 at most.
    for (size_t i = 0; i < got.size(); ++i)
      ASSERT_NEAR(got[i], want[i], 1e-5 * double(s.k) * 9) << s.m << "x" << s.n << "x" << s.k;
  }
}

TEST(HostOps, SliceAndConcat) {
  std::vector<float> in(16);
  for (size_t i = 0; i < 16; ++i)
    in[i] = float(i);
  std::vector<float> out(4);
  host::slice(in.data(), {4, 4}, {{1, 2, 2}, {1, 1, 2}}, out.data()); // rows 1,3 cols 1,2
  EXPECT_EQ(out, (std::vector<float>{5, 6, 13, 14}));
  const std::vector<float> a{1, 2, 3, 4}, b{9, 8};
  std::vector<float> cat(6);
  host::concat({a.data(), b.data()}, {{2, 2}, {2, 1}}, 1, cat.data());
  EXPECT_EQ(cat, (std::vector<float>{1, 2, 9, 3, 4, 8}));
}

// Random cuts of a 4-D tensor, whole trailing axes among them (copied as
// blocks), against the index arithmetic of the definition.
TEST(HostOps, SliceMatchesIndexArithmeticOnRandomCuts) {
  const host::Dims d{2, 5, 6, 3};
  std::vector<float> in(host::elements(d));
  for (size_t i = 0; i < in.size(); ++i)
    in[i] = float(i);
  cv::RNG rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<host::SliceAxis> axes(4);
    for (size_t a = 0; a < 4; ++a) {
      if (rng.uniform(0, 3) == 0) { // whole
        axes[a] = {0, 1, d[a]};
        continue;
      }
      const int64_t start = rng.uniform(0, int(d[a])), step = rng.uniform(1, 4);
      axes[a] = {start, step, size_t((int64_t(d[a]) - start + step - 1) / step)};
    }
    std::vector<float> out(axes[0].count * axes[1].count * axes[2].count * axes[3].count);
    host::slice(in.data(), d, axes, out.data());
    size_t k = 0;
    for (size_t i0 = 0; i0 < axes[0].count; ++i0)
      for (size_t i1 = 0; i1 < axes[1].count; ++i1)
        for (size_t i2 = 0; i2 < axes[2].count; ++i2)
          for (size_t i3 = 0; i3 < axes[3].count; ++i3) {
            const size_t idx[4] = {i0, i1, i2, i3};
            size_t src = 0;
            for (size_t a = 0; a < 4; ++a)
              src = src * d[a] + size_t(axes[a].start + int64_t(idx[a]) * axes[a].step);
            ASSERT_EQ(out[k++], in[src]) << "trial " << trial;
          }
  }
}

TEST(HostOps, GroupedConvolutionWithPadding) {
  // Two channels, depthwise 2x2 kernels, pad 1, stride 1: a 3x3 input gives 4x4.
  std::vector<float> in(18), w{1, 0, 0, 1, 0, 1, 1, 0}, bias{0.5f, -1};
  for (size_t i = 0; i < 18; ++i)
    in[i] = float(i + 1);
  host::ConvShape s;
  s.pad_top = s.pad_left = 1;
  s.groups = 2;
  const host::Dims od = host::conv_dims({1, 2, 3, 3}, {2, 1, 2, 2}, s, 1, 1);
  ASSERT_EQ(od, (host::Dims{1, 2, 4, 4}));
  std::vector<float> out(32);
  host::conv2d(in.data(), {1, 2, 3, 3}, w.data(), {2, 1, 2, 2}, bias.data(), s, out.data(), od);
  // Channel 0, output (1, 1): taps (0,0)*1 + (1,1)*1 of the padded input = in[0] + in[4].
  EXPECT_FLOAT_EQ(out[1 * 4 + 1], 1 + 5 + 0.5f);
  // Channel 1, output (0, 0): only tap (1,0)... kernel [0 1; 1 0] at (-1,-1): (−1,0)->pad,
  // (0,−1)->pad.
  EXPECT_FLOAT_EQ(out[16], -1.0f);
  // Channel 1, output (2, 2): taps (1,2) and (2,1) of channel 1 = in[9+5] + in[9+7].
  EXPECT_FLOAT_EQ(out[16 + 2 * 4 + 2], 15 + 17 - 1.0f);
}

// The convolution as ONNX defines it, one output value at a time: the
// oracle for host::conv2d, which must give the same sums to the bit.
std::vector<float> reference_conv(const std::vector<float>& in, const host::Dims& id,
                                  const std::vector<float>& w, const host::Dims& wd,
                                  const std::vector<float>& bias, const host::ConvShape& s,
                                  const host::Dims& od) {
  const size_t C = id[1], H = id[2], W = id[3], O = wd[0], CG = wd[1], KH = wd[2], KW = wd[3];
  const size_t OH = od[2], OW = od[3], OG = O / s.groups;
  std::vector<float> out(host::elements(od));
  for (size_t n = 0; n < id[0]; ++n)
    for (size_t o = 0; o < O; ++o)
      for (size_t y = 0; y < OH; ++y)
        for (size_t x = 0; x < OW; ++x) {
          float acc = bias.empty() ? 0.0f : bias[o];
          for (size_t c = 0; c < CG; ++c)
            for (size_t ky = 0; ky < KH; ++ky)
              for (size_t kx = 0; kx < KW; ++kx) {
                const int64_t iy = int64_t(y * s.stride_h + ky * s.dilation_h) - int64_t(s.pad_top);
                const int64_t ix =
                    int64_t(x * s.stride_w + kx * s.dilation_w) - int64_t(s.pad_left);
                if (iy < 0 || iy >= int64_t(H) || ix < 0 || ix >= int64_t(W))
                  continue;
                const size_t ci = (o / OG) * CG + c;
                acc += in[((n * C + ci) * H + size_t(iy)) * W + size_t(ix)] *
                       w[((o * CG + c) * KH + ky) * KW + kx];
              }
          out[((n * O + o) * OH + y) * OW + x] = acc;
        }
  return out;
}

TEST(HostOps, ConvolutionEqualsThePerValueSumsToTheBit) {
  // Random shapes around NanoTrack v3's correlation (96 channels, 4 x 4
  // kernels, pad 1 on 16 x 16), with strides, dilations, groups and
  // paddings that leave some taps wholly outside.
  cv::RNG rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    host::ConvShape s;
    const size_t groups = size_t(rng.uniform(1, 4));
    s.groups = groups;
    const size_t cg = size_t(rng.uniform(1, 4)), og = size_t(rng.uniform(1, 4));
    const size_t kh = size_t(rng.uniform(1, 6)), kw = size_t(rng.uniform(1, 6));
    s.stride_h = size_t(rng.uniform(1, 4)), s.stride_w = size_t(rng.uniform(1, 4));
    s.dilation_h = size_t(rng.uniform(1, 3)), s.dilation_w = size_t(rng.uniform(1, 3));
    s.pad_top = size_t(rng.uniform(0, 7)), s.pad_left = size_t(rng.uniform(0, 7));
    const size_t pad_bottom = size_t(rng.uniform(0, 7)), pad_right = size_t(rng.uniform(0, 7));
    const host::Dims id{size_t(rng.uniform(1, 3)), groups * cg, size_t(rng.uniform(1, 20)),
                        size_t(rng.uniform(1, 20))};
    const host::Dims wd{groups * og, cg, kh, kw};
    host::Dims od;
    try {
      od = host::conv_dims(id, wd, s, pad_bottom, pad_right);
    } catch (const std::invalid_argument&) {
      continue; // a kernel larger than the padded input
    }
    std::vector<float> in(host::elements(id)), w(host::elements(wd)), bias;
    for (float& v : in)
      v = rng.uniform(-2.0f, 2.0f);
    for (float& v : w)
      v = rng.uniform(-1.0f, 1.0f);
    if (trial % 2 == 0)
      for (size_t o = 0; o < wd[0]; ++o)
        bias.push_back(rng.uniform(-1.0f, 1.0f));
    std::vector<float> out(host::elements(od), std::nanf(""));
    host::conv2d(in.data(), id, w.data(), wd, bias.empty() ? nullptr : bias.data(), s, out.data(),
                 od);
    const std::vector<float> want = reference_conv(in, id, w, wd, bias, s, od);
    ASSERT_EQ(0, std::memcmp(out.data(), want.data(), out.size() * sizeof(float)))
        << "trial " << trial << ": input " << id[1] << "x" << id[2] << "x" << id[3] << ", kernel "
        << kh << "x" << kw << ", stride " << s.stride_h << "," << s.stride_w << ", dilation "
        << s.dilation_h << "," << s.dilation_w << ", pads " << s.pad_top << "," << s.pad_left << ","
        << pad_bottom << "," << pad_right << ", groups " << groups;
  }
  // NanoTrack v3's shape itself.
  host::ConvShape s;
  s.pad_top = s.pad_left = 1;
  s.groups = 96;
  const host::Dims id{1, 96, 16, 16}, wd{96, 1, 4, 4};
  const host::Dims od = host::conv_dims(id, wd, s, 1, 1);
  ASSERT_EQ(od, (host::Dims{1, 96, 15, 15}));
  std::vector<float> in(host::elements(id)), w(host::elements(wd));
  for (float& v : in)
    v = rng.uniform(0.0f, 4.0f);
  for (float& v : w)
    v = rng.uniform(-1.0f, 1.0f);
  std::vector<float> out(host::elements(od));
  host::conv2d(in.data(), id, w.data(), wd, nullptr, s, out.data(), od);
  const std::vector<float> want = reference_conv(in, id, w, wd, {}, s, od);
  EXPECT_EQ(0, std::memcmp(out.data(), want.data(), out.size() * sizeof(float)));
}

// A deterministic, image-like input in [0, 255].
cv::Mat test_image(int side, int seed) {
  cv::Mat img(side, side, CV_32FC3);
  cv::RNG rng{uint64_t(seed)};
  rng.fill(img, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(7, 7), 2);
  return img;
}

// Max |a - b| relative to max |b| over two tensors, a NHWC and b NCHW.
double relative_difference(const XnnpackProgram::Tensor& a, const cv::Mat& b_nchw) {
  const auto& d = a.dims;
  std::vector<float> a_nchw(a.size());
  if (d.size() == 4)
    host::nhwc_to_nchw(a.data, d, a_nchw.data());
  else
    std::copy(a.data, a.data + a.size(), a_nchw.begin());
  const float* b = b_nchw.ptr<float>();
  double diff = 0, scale = 1e-6;
  for (size_t i = 0; i < a.size(); ++i) {
    diff = std::max(diff, double(std::abs(a_nchw[i] - b[i])));
    scale = std::max(scale, double(std::abs(b[i])));
  }
  return diff / scale;
}

class XnnpackVersusOpenCv : public ::testing::TestWithParam<std::string> {};

TEST_P(XnnpackVersusOpenCv, BackboneAndHeadAgreeWithOpenCvDnn) {
  std::string why;
  ASSERT_TRUE(xnnpack_available(&why)) << why;
  const auto dir = kModels / GetParam();
  const onnx::Graph backbone = onnx::read_graph(file_bytes(dir / "backbone.onnx"));
  const onnx::Graph head = onnx::read_graph(file_bytes(dir / "upstream-head.onnx"));
  const std::string bb = read_onnx_for_opencv(dir / "backbone.onnx");
  const std::string hb = read_onnx_for_opencv(dir / "upstream-head.onnx");
  cv::dnn::Net ref_backbone = cv::dnn::readNetFromONNX(bb.data(), bb.size());
  cv::dnn::Net ref_head = cv::dnn::readNetFromONNX(hb.data(), hb.size());

  XnnpackProgram search(backbone), templ(backbone, {{"input", {1, 3, 127, 127}}}), net(head);
  SCOPED_TRACE(net.summary());
  // What each net asks for (the size of the work bound is set from these).
  RecordProperty("search_backbone", search.summary());
  RecordProperty("template_backbone", templ.summary());
  RecordProperty("head", net.summary());

  cv::Mat features[2];
  for (int k = 0; k < 2; ++k) {
    const int side = k == 0 ? 127 : 255;
    XnnpackProgram& program = k == 0 ? templ : search;
    const cv::Mat img = test_image(side, 7 + k);
    XnnpackProgram::Tensor in = program.input("input");
    ASSERT_EQ(in.size(), size_t(side * side * 3));
    std::memcpy(in.data, img.ptr<float>(), in.size() * sizeof(float)); // HWC is NHWC
    program.run();
    ref_backbone.setInput(
        cv::dnn::blobFromImage(img, 1.0, cv::Size(), cv::Scalar(), false, false, CV_32F));
    features[k] = ref_backbone.forward().clone();
    const auto out = program.output("output");
    EXPECT_LT(relative_difference(out, features[k]), 1e-4) << "backbone at " << side;
    // The head's inputs: the features just computed, each in its own layout.
    XnnpackProgram::Tensor h = net.input(k == 0 ? "input1" : "input2");
    ASSERT_EQ(h.size(), out.size());
    std::memcpy(h.data, out.data, out.size() * sizeof(float));
  }
  net.run();
  ref_head.setInput(features[0], "input1");
  ref_head.setInput(features[1], "input2");
  std::vector<cv::Mat> ref;
  ref_head.forward(ref, std::vector<cv::String>{"output1", "output2"});
  EXPECT_LT(relative_difference(net.output("output1"), ref[0]), 1e-4) << "score map";
  EXPECT_LT(relative_difference(net.output("output2"), ref[1]), 1e-4) << "box map";
}

INSTANTIATE_TEST_SUITE_P(Models, XnnpackVersusOpenCv,
                         ::testing::Values("nanotrack-v2", "nanotrack-v3"), [](const auto& info) {
                           std::string s = info.param;
                           s.erase(std::remove(s.begin(), s.end(), '-'), s.end());
                           return s;
                         });

// The detector as the tracker calls it, on both backends, frame by frame of
// real (or synthetic) footage: the template from the first frame, each
// search centred on the previous frame's truth.
class BackendsOnFootage : public ::testing::TestWithParam<std::string> {};

TEST_P(BackendsOnFootage, DetectionsAgreeToFloatPrecision) {
  const auto seq = eval::load_sequence(test::footage_dir(GetParam(), 1, 40));
  const auto& truth = seq.truth.begin()->second;
  for (const char* model : {"nanotrack-v2", "nanotrack-v3"}) {
    SCOPED_TRACE(model);
    DetectorParams p;
    p.kind = parse_detector_kind(model);
    p.model_dir = (kModels / model).string();
    p.backend = "opencv";
    const auto reference = Detector::create(p);
    p.backend = "xnnpack";
    const auto fast = Detector::create(p);
    EXPECT_EQ(reference->backend(), "opencv");
    EXPECT_EQ(fast->backend(), "xnnpack");
    const auto f0 = DetectorFrame::from(seq.load_frame(0));
    const auto t_ref = reference->make_template(f0, *truth[0]);
    const auto t_fast = fast->make_template(f0, *truth[0]);
    EXPECT_THROW(fast->detect(f0, *t_ref, {}),
                 std::logic_error); // templates stay with their backend
    int compared = 0;
    for (size_t i = 1; i < seq.frames.size() && i < truth.size(); ++i) {
      if (!truth[i - 1])
        continue;
      const auto f = DetectorFrame::from(seq.load_frame(i));
      SearchRequest q;
      q.centre = q.window_centre = truth[i - 1]->centre();
      q.prior = {truth[i - 1]->w, truth[i - 1]->h};
      const Detection a = reference->detect(f, *t_ref, q), b = fast->detect(f, *t_fast, q);
      // Scores within 1e-3; boxes within 1e-3 of a pixel of the 255 crop
      // (the nets agree to ~2e-6; a frame pixel is crop_side / 255 of those).
      EXPECT_NEAR(a.confidence, b.confidence, 1e-3) << "frame " << i;
      const double tol = 1e-3 * reference->standard_crop_side(q.prior) / 255;
      for (auto [x, y] : {std::pair{a.box.x, b.box.x},
                          {a.box.y, b.box.y},
                          {a.box.w, b.box.w},
                          {a.box.h, b.box.h},
                          {a.raw.x, b.raw.x},
                          {a.raw.w, b.raw.w}})
        EXPECT_NEAR(x, y, tol) << "frame " << i;
      ++compared;
    }
    EXPECT_GE(compared, 30);
  }
}

MT_FOOTAGE_SUITE(BackendsOnFootage, "davis_dog");

TEST(XnnpackBackend, AutoChoosesXnnpackAndSaysWhy) {
  DetectorParams p;
  p.model_dir = (kModels / "nanotrack-v2").string();
  std::string why;
  EXPECT_EQ(resolve_detector_backend(p, &why), "xnnpack");
  EXPECT_EQ(why, "XNNPACK runs the models");
  p.backend = "cpu"; // the old name
  EXPECT_EQ(resolve_detector_backend(p), "opencv");
  p.kind = DetectorKind::Ncc;
  EXPECT_EQ(resolve_detector_backend(p), "");
}

// A model folder whose head XNNPACK cannot run (an operator the converter
// does not know): xnnpack refuses it naming the node, auto falls back to
// OpenCV DNN and says why.
TEST(XnnpackBackend, AnUnknownOperatorFallsBackUnderAutoAndIsRefusedOtherwise) {
  namespace fs = std::filesystem;
  const fs::path dir =
      motiontrack::test::scratch_dir() / ("motiontrack-xnn-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  fs::copy_file(kModels / "nanotrack-v2" / "backbone.onnx", dir / "backbone.onnx",
                fs::copy_options::overwrite_existing);
  // The head with its final Exp renamed Abs (same byte length: the model
  // stays well-formed; OpenCV DNN knows Abs, the converter does not).
  std::string head = file_bytes(kModels / "nanotrack-v2" / "upstream-head.onnx");
  const std::string exp_op("\x22\x03"
                           "Exp",
                           5); // NodeProto.op_type, 3 bytes
  const size_t at = head.rfind(exp_op);
  ASSERT_NE(at, std::string::npos);
  head.replace(at, exp_op.size(),
               std::string("\x22\x03"
                           "Abs",
                           5));
  std::ofstream(dir / "upstream-head.onnx", std::ios::binary) << head;
  DetectorParams p;
  p.model_dir = dir.string();
  p.backend = "xnnpack";
  try {
    (void)resolve_detector_backend(p);
    ADD_FAILURE() << "xnnpack accepted a head it cannot run";
  } catch (const XnnpackError& e) {
    EXPECT_NE(std::string(e.what()).find("(Abs): operator not supported"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(Detector::create(p), XnnpackError);
  p.backend = "auto";
  std::string why;
  EXPECT_EQ(resolve_detector_backend(p, &why), "opencv");
  EXPECT_NE(why.find("XNNPACK not used: "), std::string::npos) << why;
  EXPECT_NE(why.find("(Abs)"), std::string::npos) << why;
  EXPECT_EQ(Detector::create(p)->backend(), "opencv");
  fs::remove_all(dir);
}

onnx::Graph one_node(const std::string& op) {
  onnx::Graph g;
  g.inputs.push_back({"x", {1, 4, 8, 8}});
  g.outputs.push_back({"y", {}});
  onnx::Node n;
  n.name = "n1", n.op_type = op, n.inputs = {"x"}, n.outputs = {"y"};
  g.nodes.push_back(n);
  return g;
}

TEST(XnnpackProgram, AnUnknownOperatorIsRefusedWithItsNode) {
  try {
    XnnpackProgram p(one_node("LpNormalization"));
    FAIL() << "accepted";
  } catch (const XnnpackError& e) {
    EXPECT_NE(std::string(e.what()).find("node 'n1' (LpNormalization)"), std::string::npos)
        << e.what();
  }
}

TEST(XnnpackProgram, BadAttributesAndShapesAreRefused) {
  onnx::Graph g = one_node("Conv");
  g.nodes[0].inputs.push_back("w");
  g.constants["w"] = onnx::Tensor{{2, 3, 3, 3}, std::vector<float>(54, 1.0f), {}, true};
  EXPECT_THROW(XnnpackProgram{g}, XnnpackError); // 3 weight channels for 4 input channels
  onnx::Graph r = one_node("Reshape");
  r.nodes[0].inputs.push_back("shape");
  r.constants["shape"] = onnx::Tensor{{2}, {}, {5, -1}, false};
  EXPECT_THROW(XnnpackProgram{r}, XnnpackError); // 256 elements do not divide by 5
  onnx::Graph missing = one_node("Relu");
  missing.nodes[0].inputs = {"nowhere"};
  EXPECT_THROW(XnnpackProgram{missing}, XnnpackError);
}

// Two models the fuzzer found (tests/fuzz/corpus/fuzz_onnx_program/crash-*):
// a node whose output nothing reads made XNNPACK assert; an input beyond an
// operator's last was looked up and not found (std::out_of_range).
TEST(XnnpackProgram, ANodeNothingReadsIsDroppedAndAnExtraInputRefused) {
  onnx::Graph g = one_node("Relu");
  onnx::Node dead;
  dead.name = "unused", dead.op_type = "Sigmoid", dead.inputs = {"x"}, dead.outputs = {"z"};
  g.nodes.push_back(dead);
  XnnpackProgram p(g);
  p.run();
  EXPECT_EQ(p.summary(), "1 XNNPACK runtimes (1 nodes), 0 host steps, 0 M multiply-adds");
  onnx::Graph extra = one_node("Relu");
  extra.nodes[0].inputs.push_back("x");
  try {
    XnnpackProgram q(extra);
    ADD_FAILURE() << "accepted";
  } catch (const XnnpackError& e) {
    EXPECT_NE(std::string(e.what()).find("2 inputs (at most 1)"), std::string::npos) << e.what();
  }
}

TEST(XnnpackProgram, SmallGraphMatchesHandResult) {
  // y = Exp(Relu(x) * c) with c a per-channel constant [1, 4, 1, 1]: XNNPACK
  // for the first two, the host for Exp, NHWC in and out.
  onnx::Graph g;
  g.inputs.push_back({"x", {1, 4, 2, 2}});
  g.outputs.push_back({"y", {}});
  g.constants["c"] = onnx::Tensor{{1, 4, 1, 1}, {0.5f, 1, 2, -1}, {}, true};
  onnx::Node relu, mul, ex;
  relu.name = "r", relu.op_type = "Relu", relu.inputs = {"x"}, relu.outputs = {"a"};
  mul.name = "m", mul.op_type = "Mul", mul.inputs = {"a", "c"}, mul.outputs = {"b"};
  ex.name = "e", ex.op_type = "Exp", ex.inputs = {"b"}, ex.outputs = {"y"};
  g.nodes = {relu, mul, ex};
  XnnpackProgram p(g);
  auto in = p.input("x");
  for (size_t i = 0; i < 16; ++i)
    in.data[i] = float(i % 3) - 1.0f; // NHWC: channel = i % 4
  p.run();
  const auto out = p.output("y");
  for (size_t i = 0; i < 16; ++i) {
    const float c[] = {0.5f, 1, 2, -1};
    EXPECT_NEAR(out.data[i], std::exp(std::max(0.0f, float(i % 3) - 1.0f) * c[i % 4]), 1e-6);
  }
  EXPECT_EQ(p.summary(), "1 XNNPACK runtimes (2 nodes), 1 host steps, 0 M multiply-adds");
}

// Values of an NCHW tensor written to (or read from) a program's NHWC
// buffer, so that the expectations below are in ONNX's own layout.
void set_nchw(XnnpackProgram::Tensor t, const std::vector<float>& nchw) {
  ASSERT_EQ(t.size(), nchw.size());
  host::nchw_to_nhwc(nchw.data(), t.dims, t.data);
}
std::vector<float> get_nchw(const XnnpackProgram::Tensor& t) {
  std::vector<float> out(t.size());
  host::nhwc_to_nchw(t.data, t.dims, out.data());
  return out;
}

onnx::Node node(const std::string& name, const std::string& op, std::vector<std::string> in,
                const std::string& out) {
  onnx::Node n;
  n.name = name, n.op_type = op, n.inputs = std::move(in), n.outputs = {out};
  return n;
}

onnx::Attribute ints(std::vector<int64_t> v) {
  onnx::Attribute a;
  a.ints = std::move(v);
  return a;
}

onnx::Attribute text(const std::string& v) {
  onnx::Attribute a;
  a.s = v;
  return a;
}

// Padded positions never win: on an input of negative values a window at
// the edge takes the maximum of its pixels inside the image (not 0).
TEST(XnnpackProgram, MaxPoolTakesTheMaximumOfEachWindowInsideTheImage) {
  const size_t C = 2, H = 5, W = 6;
  std::vector<float> x(C * H * W);
  cv::RNG rng(3);
  for (float& v : x)
    v = -float(rng.uniform(1.0, 100.0));
  for (const auto& [k, pad, stride] :
       std::vector<std::tuple<int, int, int>>{{3, 1, 1}, {5, 2, 2}, {2, 0, 2}}) {
    SCOPED_TRACE("kernel " + std::to_string(k) + " pad " + std::to_string(pad) + " stride " +
                 std::to_string(stride));
    onnx::Graph g;
    g.inputs.push_back({"x", {1, int64_t(C), int64_t(H), int64_t(W)}});
    g.outputs.push_back({"y", {}});
    onnx::Node pool = node("pool", "MaxPool", {"x"}, "y");
    pool.attributes["kernel_shape"] = ints({k, k});
    pool.attributes["pads"] = ints({pad, pad, pad, pad});
    pool.attributes["strides"] = ints({stride, stride});
    g.nodes = {pool};
    XnnpackProgram p(g);
    set_nchw(p.input("x"), x);
    p.run();
    const auto out = p.output("y");
    const size_t oh = (H + 2 * pad - k) / stride + 1, ow = (W + 2 * pad - k) / stride + 1;
    ASSERT_EQ(out.dims, (std::vector<size_t>{1, C, oh, ow}));
    const std::vector<float> y = get_nchw(out);
    for (size_t c = 0; c < C; ++c)
      for (size_t oy = 0; oy < oh; ++oy)
        for (size_t ox = 0; ox < ow; ++ox) {
          float best = -1e30f;
          for (int dy = 0; dy < k; ++dy)
            for (int dx = 0; dx < k; ++dx) {
              const int iy = int(oy) * stride - pad + dy, ix = int(ox) * stride - pad + dx;
              if (iy >= 0 && ix >= 0 && iy < int(H) && ix < int(W))
                best = std::max(best, x[(c * H + size_t(iy)) * W + size_t(ix)]);
            }
          EXPECT_EQ(y[(c * oh + oy) * ow + ox], best) << c << " " << oy << " " << ox;
        }
  }
}

// Nearest-neighbour upsampling by an integer factor, from scales (as
// YOLOX's graph gives them) or from sizes: every pixel repeated, exactly.
TEST(XnnpackProgram, ResizeByAnIntegerFactorRepeatsEachPixel) {
  const size_t C = 3, H = 4, W = 5;
  std::vector<float> x(C * H * W);
  for (size_t i = 0; i < x.size(); ++i)
    x[i] = float(i) * 0.37f - 7;
  for (const size_t s : {2, 3}) {
    SCOPED_TRACE("factor " + std::to_string(s));
    onnx::Graph g;
    g.inputs.push_back({"x", {1, int64_t(C), int64_t(H), int64_t(W)}});
    g.outputs.push_back({"y", {}});
    onnx::Node resize;
    if (s == 2) { // Resize-11 with scales, asymmetric coordinates, floor
      g.constants["scales"] = onnx::Tensor{{4}, {1, 1, 2, 2}, {}, true};
      resize = node("up", "Resize", {"x", "", "scales"}, "y");
      resize.attributes["coordinate_transformation_mode"] = text("asymmetric");
      resize.attributes["nearest_mode"] = text("floor");
      resize.attributes["mode"] = text("nearest");
    } else { // with sizes and the defaults (half-pixel, round prefer floor)
      g.constants["scales"] = onnx::Tensor{{0}, {}, {}, true};
      g.constants["sizes"] =
          onnx::Tensor{{4}, {}, {1, int64_t(C), int64_t(3 * H), int64_t(3 * W)}, false};
      resize = node("up", "Resize", {"x", "", "scales", "sizes"}, "y");
    }
    g.nodes = {resize};
    XnnpackProgram p(g);
    set_nchw(p.input("x"), x);
    p.run();
    const auto out = p.output("y");
    ASSERT_EQ(out.dims, (std::vector<size_t>{1, C, s * H, s * W}));
    const std::vector<float> y = get_nchw(out);
    for (size_t c = 0; c < C; ++c)
      for (size_t oy = 0; oy < s * H; ++oy)
        for (size_t ox = 0; ox < s * W; ++ox)
          ASSERT_EQ(y[(c * s * H + oy) * s * W + ox], x[(c * H + oy / s) * W + ox / s])
              << c << " " << oy << " " << ox;
  }
}

TEST(XnnpackProgram, AResizeThatIsNotARepetitionIsRefusedWithItsNode) {
  onnx::Graph g = one_node("Resize");
  g.constants["scales"] = onnx::Tensor{{4}, {1, 1, 2, 2}, {}, true};
  g.nodes[0].inputs = {"x", "", "scales"};
  g.nodes[0].attributes["mode"] = text("linear");
  try {
    XnnpackProgram p(g);
    FAIL() << "accepted";
  } catch (const XnnpackError& e) {
    EXPECT_NE(std::string(e.what()).find("node 'n1' (Resize)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("mode linear"), std::string::npos) << e.what();
  }
  g.nodes[0].attributes["mode"] = text("nearest");
  g.constants["scales"] = onnx::Tensor{{4}, {1, 1, 1.5f, 1.5f}, {}, true};
  EXPECT_THROW(XnnpackProgram{g}, XnnpackError); // not an integer factor
}

// YOLOX's first layer (Focus): strided Slices of the image, concatenated
// on channels. On a value XNNPACK computed they run channels-last, with
// no layout change in between: the same values as in NCHW.
TEST(XnnpackProgram, SliceAndConcatOfAComputedValueRunChannelsLast) {
  const size_t C = 4, H = 6, W = 6;
  onnx::Graph g;
  g.inputs.push_back({"x", {1, int64_t(C), int64_t(H), int64_t(W)}});
  g.outputs.push_back({"y", {}});
  g.constants["even"] = onnx::Tensor{{2}, {}, {0, 0}, false};
  g.constants["odd"] = onnx::Tensor{{2}, {}, {1, 1}, false};
  g.constants["end"] = onnx::Tensor{{2}, {}, {int64_t(H), int64_t(W)}, false};
  g.constants["axes"] = onnx::Tensor{{2}, {}, {2, 3}, false};
  g.constants["steps"] = onnx::Tensor{{2}, {}, {2, 2}, false};
  onnx::Node cat = node("cat", "Concat", {"a", "b"}, "y");
  cat.attributes["axis"].i = 1;
  g.nodes = {node("relu", "Relu", {"x"}, "r"),
             node("even", "Slice", {"r", "even", "end", "axes", "steps"}, "a"),
             node("odd", "Slice", {"r", "odd", "end", "axes", "steps"}, "b"), cat};
  XnnpackProgram p(g);
  std::vector<float> x(C * H * W);
  for (size_t i = 0; i < x.size(); ++i)
    x[i] = float(i % 7) - 3;
  set_nchw(p.input("x"), x);
  p.run();
  const auto out = p.output("y");
  ASSERT_EQ(out.dims, (std::vector<size_t>{1, 2 * C, H / 2, W / 2}));
  const std::vector<float> y = get_nchw(out);
  for (size_t c = 0; c < 2 * C; ++c)
    for (size_t oy = 0; oy < H / 2; ++oy)
      for (size_t ox = 0; ox < W / 2; ++ox) {
        const size_t off = c < C ? 0 : 1, ic = c % C;
        const float v = x[(ic * H + 2 * oy + off) * W + 2 * ox + off];
        EXPECT_EQ(y[(c * (H / 2) + oy) * (W / 2) + ox], std::max(0.0f, v));
      }
  EXPECT_EQ(p.summary(), "1 XNNPACK runtimes (1 nodes), 3 host steps, 0 M multiply-adds");
}

// An input of fuzz_onnx_program's corpus (every fuzz run replays it first).
std::string corpus_input(const std::string& name) {
  return file_bytes(std::filesystem::path(MOTIONTRACK_SOURCE_DIR) /
                    "tests/fuzz/corpus/fuzz_onnx_program" / name);
}

// The fuzzer's seed of YOLOX's operators (MaxPool, Resize, a strided
// Slice, Concat), written by hand: read, converted and run.
TEST(XnnpackProgram, TheSeedOfYoloxsOperatorsConvertsAndRuns) {
  const onnx::Graph g = onnx::read_graph(corpus_input("yolox-ops.onnx"));
  XnnpackProgram program(g);
  program.run();
  EXPECT_EQ(program.output("y").dims, (std::vector<size_t>{1, 8, 8, 8}));
}

// Found by fuzz_onnx_program in a 10-minute run: a 1 KB model
// whose 2448 x 2448 MatMul, within the old bounds (256 MiB a value, 1 GiB
// in all), took 3.5 s of CPU under ASan. The bounds are now 16 MiB a value
// and 64 MiB in all (4x NanoTrack's need): the model is refused at once.
TEST(XnnpackProgramLimits, AModelThatAsksForTooMuchTensorMemoryIsRefused) {
  const std::string bytes = corpus_input("timeout-large-tensors");
  ASSERT_FALSE(bytes.empty());
  const auto t0 = std::chrono::steady_clock::now();
  try {
    const onnx::Graph g = onnx::read_graph(bytes);
    XnnpackProgram program(g);
    program.run();
    FAIL() << "accepted";
  } catch (const XnnpackError& e) {
    // The node named with the shape it asked for (a 2448 x 2448 MatMul).
    EXPECT_NE(std::string(e.what()).find("too large"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("MatMul"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
}

// Found by the next 10-minute run: a 1.2 KB model within the memory bounds
// whose chained host MatMuls (ending in an Exp) asked for billions of
// multiply-adds, 9.3 s of CPU under ASan. Refused now for the work it asks
// for, before anything runs.
TEST(XnnpackProgramLimits, AModelThatAsksForTooMuchWorkIsRefused) {
  const std::string bytes = corpus_input("timeout-host-work");
  ASSERT_FALSE(bytes.empty());
  try {
    const onnx::Graph g = onnx::read_graph(bytes);
    XnnpackProgram program(g);
    FAIL() << "accepted: " << program.summary();
  } catch (const XnnpackError& e) {
    EXPECT_NE(std::string(e.what()).find("G multiply-adds a run"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("MatMul"), std::string::npos) << e.what();
  }
}

// Found by the same run after the fix above: a tensor with an empty float
// list made onnx_graph memcpy into an empty vector's null data() (undefined
// behaviour, caught by UBSan). The input is a corpus entry, so every fuzz
// run (CI's too) replays it under UBSan.
TEST(XnnpackProgramLimits, AnEmptyFloatListIsReadWithoutUndefinedBehaviour) {
  const std::string bytes = corpus_input("crash-empty-float-list");
  ASSERT_FALSE(bytes.empty());
  std::string outcome = "accepted";
  try {
    const onnx::Graph g = onnx::read_graph(bytes);
    XnnpackProgram program(g);
    program.run();
  } catch (const wire::FormatError& e) {
    outcome = std::string("format: ") + e.what();
  } catch (const XnnpackError& e) {
    outcome = std::string("xnnpack: ") + e.what();
  }
  // Read past the empty list (the undefined memcpy was on the way), then
  // refused for what it is: a field of a wire type protobuf does not have.
  EXPECT_EQ(outcome, "format: protobuf: unsupported wire type 4");
}

} // namespace
