#include "pipeline/detect/onnx/int8.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace motiontrack::int8 {
namespace {

// A range narrower than this is a constant value: give it a tiny span so
// that the scale stays a normal positive number, as XNNPACK requires.
constexpr float kMinSpan = 1e-6f;

} // namespace

Quantisation quantise_range(Range r) {
  float lo = std::min(r.lo, 0.0f), hi = std::max(r.hi, 0.0f);
  if (hi - lo < kMinSpan)
    hi = lo + kMinSpan;
  Quantisation q;
  q.scale = (hi - lo) / 255.0f;
  const float zero = -128.0f - lo / q.scale;
  q.zero_point = int32_t(std::clamp(std::lround(zero), -128L, 127L));
  return q;
}

ChannelWeights quantise_per_channel(const std::vector<float>& values, size_t channels) {
  if (channels == 0 || values.size() % channels != 0)
    throw std::invalid_argument("weights do not split into equal channels");
  const size_t run = values.size() / channels;
  ChannelWeights w;
  w.values.resize(values.size());
  w.scales.resize(channels);
  for (size_t c = 0; c < channels; ++c) {
    float largest = 0;
    for (size_t k = 0; k < run; ++k)
      largest = std::max(largest, std::fabs(values[c * run + k]));
    const float scale = largest > 0 ? largest / 127.0f : 1.0f;
    w.scales[c] = scale;
    for (size_t k = 0; k < run; ++k)
      w.values[c * run + k] =
          int8_t(std::clamp(std::lround(values[c * run + k] / scale), -127L, 127L));
  }
  return w;
}

std::vector<int32_t> quantise_bias(const std::vector<float>& bias, float input_scale,
                                   const std::vector<float>& channel_scales) {
  std::vector<int32_t> out(bias.size());
  for (size_t c = 0; c < bias.size(); ++c) {
    const double q = double(bias[c]) / (double(input_scale) * channel_scales[c]);
    out[c] = int32_t(std::clamp(std::llround(q), -(1LL << 30), 1LL << 30));
  }
  return out;
}

} // namespace motiontrack::int8
