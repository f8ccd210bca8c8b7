// The converter's 8-bit path: how ranges and weights become XNNPACK's
// parameters, and a MobileNetV3 block (NanoTrack's backbone is made of
// them) run in 8 bits against the same block in fp32, on inputs drawn from
// the distribution it was calibrated on.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include <gtest/gtest.h>

#include "pipeline/detect/onnx/int8.h"
#include "pipeline/detect/onnx/onnx_graph.h"
#include "pipeline/detect/onnx/xnnpack_program.h"

using namespace motiontrack;

namespace {

TEST(Int8, ARangeIsWidenedToHoldZeroWhichIsExact) {
  const int8::Quantisation pixels = int8::quantise_range({0, 255});
  EXPECT_FLOAT_EQ(pixels.scale, 1.0f); // 0..255 grey levels: exact
  EXPECT_EQ(pixels.zero_point, -128);
  const int8::Quantisation positive = int8::quantise_range({2, 6}); // widened to [0, 6]
  EXPECT_EQ(positive.zero_point, -128);
  EXPECT_FLOAT_EQ(positive.scale, 6.0f / 255.0f);
  const int8::Quantisation both = int8::quantise_range({-1, 3});
  EXPECT_NEAR((127 - both.zero_point) * both.scale, 3.0f, both.scale);
  EXPECT_NEAR((-128 - both.zero_point) * both.scale, -1.0f, both.scale);
  EXPECT_GT(int8::quantise_range({0, 0}).scale, 0.0f); // a constant: still a usable scale
}

TEST(Int8, EachChannelKeepsItsOwnPrecision) {
  std::vector<float> w = {100, -50, 25, 0.01f, -0.005f, 0.0025f, 0, 0, 0};
  const int8::ChannelWeights q = int8::quantise_per_channel(w, 3);
  ASSERT_EQ(q.scales.size(), 3u);
  EXPECT_FLOAT_EQ(q.scales[0], 100.0f / 127);
  EXPECT_FLOAT_EQ(q.scales[1], 0.01f / 127);
  EXPECT_FLOAT_EQ(q.scales[2], 1.0f); // all zero
  for (size_t c = 0; c < 3; ++c)
    for (size_t k = 0; k < 3; ++k)
      EXPECT_NEAR(q.values[c * 3 + k] * q.scales[c], w[c * 3 + k], q.scales[c] / 2 + 1e-9f);
  EXPECT_EQ(q.values[0], 127);
  EXPECT_THROW(int8::quantise_per_channel(w, 4), std::invalid_argument);
  const std::vector<int32_t> b = int8::quantise_bias({1.0f, -2.0f}, 0.5f, {0.25f, 0.1f});
  EXPECT_EQ(b, (std::vector<int32_t>{8, -40}));
}

// One inverted-residual block of MobileNetV3: expand, HardSwish, depthwise,
// ReLU, squeeze-and-excite (pool, two fully connected layers, hard
// sigmoid, scale), project, residual add.
class Block {
public:
  explicit Block(unsigned seed) : rng_(seed) {
    g.inputs.push_back({"x", {1, 16, 12, 12}});
    conv("expand", "x", "e", 32, 16, 1, 1);
    add_node("hs", "HardSwish", {"e"}, "h");
    conv("depthwise", "h", "d", 32, 1, 3, 32);
    add_node("relu", "Relu", {"d"}, "r");
    add_node("pool", "GlobalAveragePool", {"r"}, "p");
    shape("flat", {1, 32});
    add_node("flatten", "Reshape", {"p", "flat"}, "pf");
    gemm("fc1", "pf", "f1", 8, 32);
    add_node("fc1_relu", "Relu", {"f1"}, "f1r");
    gemm("fc2", "f1r", "f2", 32, 8);
    add_node("gate", "HardSigmoid", {"f2"}, "s");
    g.nodes.back().attributes["alpha"].f = 1.0f / 6;
    shape("square", {1, 32, 1, 1});
    add_node("unflatten", "Reshape", {"s", "square"}, "s4");
    add_node("excite", "Mul", {"r", "s4"}, "m");
    conv("project", "m", "j", 16, 32, 1, 1);
    add_node("residual", "Add", {"j", "x"}, "y");
    g.outputs.push_back({"y", {}});
  }

  void fill(XnnpackProgram& p, unsigned seed) const {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1, 1);
    const auto in = p.input("x");
    for (size_t i = 0; i < in.size(); ++i)
      in.data[i] = u(rng);
  }

  onnx::Graph g;

private:
  void add_node(const std::string& name, const std::string& op, std::vector<std::string> in,
                const std::string& out) {
    onnx::Node n;
    n.name = name, n.op_type = op, n.inputs = std::move(in), n.outputs = {out};
    g.nodes.push_back(std::move(n));
  }
  onnx::Tensor random(std::vector<int64_t> dims, float sigma) {
    onnx::Tensor t;
    t.dims = std::move(dims), t.is_float = true;
    std::normal_distribution<float> d(0, sigma);
    for (int64_t i = 0; i < t.elements(); ++i)
      t.floats.push_back(d(rng_));
    return t;
  }
  void conv(const std::string& name, const std::string& in, const std::string& out, int64_t o,
            int64_t cg, int64_t k, int64_t groups) {
    g.constants[name + ".w"] = random({o, cg, k, k}, 1.0f / std::sqrt(float(cg * k * k)));
    g.constants[name + ".b"] = random({o}, 0.1f);
    add_node(name, "Conv", {in, name + ".w", name + ".b"}, out);
    g.nodes.back().attributes["group"].i = groups;
    const int64_t pad = k / 2;
    g.nodes.back().attributes["pads"].ints = {pad, pad, pad, pad};
  }
  void gemm(const std::string& name, const std::string& in, const std::string& out, int64_t n,
            int64_t k) {
    g.constants[name + ".w"] = random({n, k}, 1.0f / std::sqrt(float(k)));
    g.constants[name + ".b"] = random({n}, 0.1f);
    add_node(name, "Gemm", {in, name + ".w", name + ".b"}, out);
    g.nodes.back().attributes["transB"].i = 1;
  }
  void shape(const std::string& name, std::vector<int64_t> dims) {
    g.constants[name] = onnx::Tensor{{int64_t(dims.size())}, {}, std::move(dims), false};
  }
  std::mt19937 rng_;
};

int8::Ranges calibrate(const Block& block, int runs) {
  return motiontrack::calibrate(
      block.g, {}, runs, [&](XnnpackProgram& p, int k) { block.fill(p, 100 + unsigned(k)); });
}

double relative_rms(const XnnpackProgram::Tensor& a, const XnnpackProgram::Tensor& b) {
  double num = 0, den = 0;
  for (size_t i = 0; i < a.size(); ++i)
    num += std::pow(a.data[i] - b.data[i], 2), den += std::pow(a.data[i], 2);
  return std::sqrt(num / den);
}

TEST(XnnpackInt8, ExposedValuesAreTheGraphsOwn) {
  Block block(1);
  const int8::Ranges ranges = calibrate(block, 1);
  EXPECT_EQ(ranges.count("x"), 1u);
  ASSERT_EQ(ranges.count("r"), 1u);
  EXPECT_GE(ranges.at("r").lo, 0.0f); // after a ReLU
  ASSERT_EQ(ranges.count("s"), 1u);
  EXPECT_GE(ranges.at("s").lo, 0.0f); // after a hard sigmoid
  EXPECT_LE(ranges.at("s").hi, 1.0f);
  EXPECT_EQ(ranges.count("expand.w"), 0u); // constants are not computed values
}

// 8-bit activations through 13 quantised nodes: each rounding is at most
// half a step of a 256-level range, so the block's error stays a small
// fraction of the output's RMS; the bound leaves room above what these
// seeds give.
TEST(XnnpackInt8, AMobileNetBlockInEightBitsAgreesWithFp32) {
  Block block(2);
  const int8::Ranges ranges = calibrate(block, 16);
  XnnpackProgram fp32(block.g);
  XnnpackProgram::Options options;
  options.int8 = &ranges;
  XnnpackProgram int8(block.g, {}, options);
  // Everything but the HardSwish (fp32 only in this XNNPACK).
  EXPECT_EQ(int8.int8_nodes(), 13) << int8.summary();
  EXPECT_EQ(fp32.int8_nodes(), 0);
  for (unsigned seed : {7u, 8u, 9u}) { // inputs never calibrated on
    block.fill(fp32, seed);
    block.fill(int8, seed);
    fp32.run();
    int8.run();
    EXPECT_LT(relative_rms(fp32.output("y"), int8.output("y")), 0.02) << seed;
  }
}

TEST(XnnpackInt8, AValueWithoutARangeKeepsItsNodeInFp32) {
  Block block(3);
  int8::Ranges ranges = calibrate(block, 8);
  ranges.erase("j"); // the projection's output
  XnnpackProgram::Options options;
  options.int8 = &ranges;
  XnnpackProgram int8(block.g, {}, options);
  XnnpackProgram fp32(block.g);
  EXPECT_EQ(int8.int8_nodes(), 11) << int8.summary(); // neither the projection nor the add
  block.fill(fp32, 5);
  block.fill(int8, 5);
  fp32.run();
  int8.run();
  EXPECT_LT(relative_rms(fp32.output("y"), int8.output("y")), 0.02);
}

} // namespace

// A model the fuzzer found: a fully connected layer whose weights are so
// small beside its output's range that the rescaling factor fell below
// XNNPACK's bound, on which it asserts (ending the process). Such a node
// now stays fp32, and the rest of the model still runs in 8 bits.
TEST(XnnpackInt8, ANodeWhoseRescalingXnnpackCannotTakeStaysFp32) {
  std::ifstream in(std::filesystem::path(MOTIONTRACK_SOURCE_DIR) /
                       "tests/fuzz/corpus/fuzz_onnx_program/crash-int8-rescale-below-xnnpack-bound",
                   std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const onnx::Graph g = onnx::read_graph(bytes);
  const int8::Ranges ranges = motiontrack::calibrate(g, {}, 1, [](XnnpackProgram&, int) {});
  XnnpackProgram::Options options;
  options.int8 = &ranges;
  XnnpackProgram quantised(g, {}, options);
  quantised.run();
  // Of its 8 XNNPACK nodes, 3 run in 8 bits; the fully connected one does not.
  EXPECT_EQ(quantised.summary(), "1 XNNPACK runtimes (8 nodes (3 in 8 bits)), 6 host steps, 0 M "
                                 "multiply-adds");
}
