// What an 8-bit program needs beyond the graph: the range each computed
// value took on calibration inputs (the activations' scales come from it),
// and how a range and a weight tensor become XNNPACK's signed 8-bit
// parameters.
//
// Activations are asymmetric (a zero point, so that a ReLU's [0, max]
// uses all 256 levels); weights are symmetric, one scale per output
// channel (XNNPACK's qcint8), so that a channel of small weights keeps
// its precision beside a channel of large ones.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace motiontrack::int8 {

struct Range {
  float lo = 0, hi = 0;
};
// Value name (as the ONNX graph names it) -> the range it took.
using Ranges = std::map<std::string, Range, std::less<>>;

struct Quantisation {
  float scale = 1;
  int32_t zero_point = 0;
};

// The parameters that map [lo, hi] (widened to hold 0, so that padding and
// a ReLU's floor are exact) onto -128..127.
Quantisation quantise_range(Range r);

// Per-channel symmetric weights: `values` holds `channels` runs of equal
// length; each run gets scale max|w| / 127 (1 for an all-zero run).
struct ChannelWeights {
  std::vector<int8_t> values;
  std::vector<float> scales;
};
ChannelWeights quantise_per_channel(const std::vector<float>& values, size_t channels);

// A bias for those weights: b / (input scale x channel scale), rounded.
std::vector<int32_t> quantise_bias(const std::vector<float>& bias, float input_scale,
                                   const std::vector<float>& channel_scales);

} // namespace motiontrack::int8
