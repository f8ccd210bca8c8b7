// The few tensor operations that XNNPACK's 2022 subgraph API has no node
// for, done on the host between XNNPACK runtimes: layout changes, Transpose,
// MatMul of two runtime tensors, Slice, Concat, a convolution whose weights
// are computed at run time, Exp. All work on dense row-major ("plain")
// float tensors with the ONNX meaning of their dimensions; none allocates.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace motiontrack::host {

using Dims = std::vector<size_t>;

size_t elements(const Dims& dims);

// [N, C, H, W] plain <-> [N, H, W, C] (XNNPACK's layout for 4-D tensors).
void nchw_to_nhwc(const float* in, const Dims& nchw, float* out);
void nhwc_to_nchw(const float* in, const Dims& nchw, float* out);

// out = in with its axes permuted: out dim i is in dim perm[i]. Rank <= 6.
void transpose(const float* in, const Dims& in_dims, const std::vector<size_t>& perm, float* out);

// Batched matrix product over the last two axes, the leading axes
// broadcast as numpy does (ranks 2 to 4).
Dims matmul_dims(const Dims& a, const Dims& b); // throws std::invalid_argument
void matmul(const float* a, const Dims& a_dims, const float* b, const Dims& b_dims, float* out);

// ONNX Slice with its constant starts/ends/axes/steps already normalised:
// one (start, step, count) per input axis.
struct SliceAxis {
  int64_t start = 0, step = 1;
  size_t count = 0;
};
void slice(const float* in, const Dims& in_dims, const std::vector<SliceAxis>& axes, float* out);

// Concatenation along `axis` of tensors equal in every other dimension.
void concat(const std::vector<const float*>& ins, const std::vector<Dims>& in_dims, size_t axis,
            float* out);

// 2-D convolution in NCHW with OIHW weights (ONNX Conv), groups dividing
// both channel counts; bias may be null.
struct ConvShape {
  size_t pad_top = 0, pad_left = 0, stride_h = 1, stride_w = 1, dilation_h = 1, dilation_w = 1;
  size_t groups = 1;
};
Dims conv_dims(const Dims& input, const Dims& weights, const ConvShape& s, size_t pad_bottom,
               size_t pad_right);
void conv2d(const float* in, const Dims& in_dims, const float* w, const Dims& w_dims,
            const float* bias, const ConvShape& s, float* out, const Dims& out_dims);

void exp(const float* in, size_t n, float* out);

} // namespace motiontrack::host
