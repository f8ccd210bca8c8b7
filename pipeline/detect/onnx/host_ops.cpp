#include "pipeline/detect/onnx/host_ops.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#if defined(__SSE2__)
#include <xmmintrin.h> // part of x86-64 itself
#endif

#include <Eigen/Core>

#include "pipeline/common/cpu_features.h"
#include "pipeline/detect/onnx/matmul_kernels.h"

namespace motiontrack::host {

size_t elements(const Dims& dims) {
  size_t n = 1;
  for (size_t d : dims)
    n *= d;
  return n;
}

namespace {

#if defined(__SSE2__)
// A 4 x 4 block: rows of `in` (stride in_stride) become columns of `out`.
void transpose_4x4(const float* in, size_t in_stride, float* out, size_t out_stride) {
  __m128 r0 = _mm_loadu_ps(in), r1 = _mm_loadu_ps(in + in_stride);
  __m128 r2 = _mm_loadu_ps(in + 2 * in_stride), r3 = _mm_loadu_ps(in + 3 * in_stride);
  _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
  _mm_storeu_ps(out, r0);
  _mm_storeu_ps(out + out_stride, r1);
  _mm_storeu_ps(out + 2 * out_stride, r2);
  _mm_storeu_ps(out + 3 * out_stride, r3);
}
#endif

// out [cols, rows] = in [rows, cols] transposed. By tiles, so that the reads
// and the writes each stay within a few cache lines at a time: the layout
// changes around XNNPACK's runs transpose 48-96 channels by 64-256 positions,
// and element by element every write of one went to another cache line.
void transpose_matrix(const float* in, size_t rows, size_t cols, float* out) {
  constexpr size_t kTile = 16;
  for (size_t r0 = 0; r0 < rows; r0 += kTile)
    for (size_t c0 = 0; c0 < cols; c0 += kTile) {
      const size_t r1 = std::min(rows, r0 + kTile), c1 = std::min(cols, c0 + kTile);
      size_t r = r0;
#if defined(__SSE2__)
      for (; r + 4 <= r1; r += 4) {
        size_t c = c0;
        for (; c + 4 <= c1; c += 4)
          transpose_4x4(in + r * cols + c, cols, out + c * rows + r, rows);
        for (; c < c1; ++c)
          for (size_t k = r; k < r + 4; ++k)
            out[c * rows + k] = in[k * cols + c];
      }
#endif
      for (; r < r1; ++r)
        for (size_t c = c0; c < c1; ++c)
          out[c * rows + r] = in[r * cols + c];
    }
}

} // namespace

void nchw_to_nhwc(const float* in, const Dims& d, float* out) {
  const size_t N = d[0], C = d[1], HW = d[2] * d[3];
  for (size_t n = 0; n < N; ++n) // [C, HW] -> [HW, C]
    transpose_matrix(in + n * C * HW, C, HW, out + n * C * HW);
}

void nhwc_to_nchw(const float* in, const Dims& d, float* out) {
  const size_t N = d[0], C = d[1], HW = d[2] * d[3];
  for (size_t n = 0; n < N; ++n) // [HW, C] -> [C, HW]
    transpose_matrix(in + n * C * HW, HW, C, out + n * C * HW);
}

void transpose(const float* in, const Dims& in_dims, const std::vector<size_t>& perm, float* out) {
  const size_t rank = in_dims.size();
  if (rank > 6 || perm.size() != rank)
    throw std::invalid_argument("transpose: rank above 6 or a permutation of the wrong length");
  // The last two axes swapped, the others kept (NanoTrack's heads): a batch
  // of matrix transposes.
  bool last_two_swapped = rank >= 2 && perm[rank - 2] == rank - 1 && perm[rank - 1] == rank - 2;
  for (size_t i = 0; i + 2 < rank; ++i)
    last_two_swapped = last_two_swapped && perm[i] == i;
  if (last_two_swapped) {
    const size_t rows = in_dims[rank - 2], cols = in_dims[rank - 1], n = elements(in_dims);
    for (size_t offset = 0; rows * cols > 0 && offset < n; offset += rows * cols)
      transpose_matrix(in + offset, rows, cols, out + offset);
    return;
  }
  size_t in_stride[6] = {}, out_dims[6] = {}, stride[6] = {};
  for (size_t i = rank, s = 1; i-- > 0; s *= in_dims[i])
    in_stride[i] = s;
  for (size_t i = 0; i < rank; ++i)
    out_dims[i] = in_dims[perm[i]], stride[i] = in_stride[perm[i]];
  size_t index[6] = {};
  const size_t n = elements(in_dims);
  size_t src = 0;
  for (size_t k = 0; k < n; ++k) {
    out[k] = in[src];
    for (size_t i = rank; i-- > 0;) { // odometer over the output's indices
      src += stride[i];
      if (++index[i] < out_dims[i])
        break;
      src -= stride[i] * out_dims[i];
      index[i] = 0;
    }
  }
}

namespace {

// Leading (batch) dimensions padded to `rank` - 2 with ones.
Dims batch_of(const Dims& d, size_t rank) {
  Dims b(rank - 2, 1);
  for (size_t i = 0; i + 2 < d.size(); ++i)
    b[rank - d.size() + i] = d[i];
  return b;
}

} // namespace

Dims matmul_dims(const Dims& a, const Dims& b) {
  if (a.size() < 2 || b.size() < 2 || a.size() > 4 || b.size() > 4)
    throw std::invalid_argument("MatMul: operands of rank 2 to 4 only");
  if (a[a.size() - 1] != b[b.size() - 2])
    throw std::invalid_argument("MatMul: inner dimensions differ");
  const size_t rank = std::max(a.size(), b.size());
  const Dims ba = batch_of(a, rank), bb = batch_of(b, rank);
  Dims out;
  for (size_t i = 0; i + 2 < rank; ++i) {
    if (ba[i] != bb[i] && ba[i] != 1 && bb[i] != 1)
      throw std::invalid_argument("MatMul: batch dimensions do not broadcast");
    out.push_back(std::max(ba[i], bb[i]));
  }
  out.push_back(a[a.size() - 2]);
  out.push_back(b[b.size() - 1]);
  return out;
}

void matmul(const float* a, const Dims& a_dims, const float* b, const Dims& b_dims, float* out) {
  using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Dims od = matmul_dims(a_dims, b_dims);
  const size_t rank = od.size();
  const Dims ba = batch_of(a_dims, rank), bb = batch_of(b_dims, rank);
  const size_t M = od[rank - 2], N = od[rank - 1], K = a_dims.back();
  size_t batches = 1;
  for (size_t i = 0; i + 2 < rank; ++i)
    batches *= od[i];
  for (size_t k = 0; k < batches; ++k) {
    // The batch index of each operand: the output's, with broadcast axes at 0.
    size_t rest = k, ia = 0, ib = 0, sa = 1, sb = 1;
    for (size_t i = rank - 2; i-- > 0;) {
      const size_t idx = rest % od[i];
      rest /= od[i];
      ia += (ba[i] == 1 ? 0 : idx) * sa, sa *= ba[i];
      ib += (bb[i] == 1 ? 0 : idx) * sb, sb *= bb[i];
    }
    const float* a_k = a + ia * M * K;
    const float* b_k = b + ib * K * N;
    float* c_k = out + k * M * N;
#if defined(MOTIONTRACK_AVX2_KERNELS)
    if (cpu_has_avx2()) { // twice Eigen's speed, built for SSE2 (NanoTrack: its sums to the bit)
      matmul_detail::matmul_avx2(a_k, b_k, c_k, M, N, K);
      continue;
    }
#endif
    Eigen::Map<const Matrix> A(a_k, Eigen::Index(M), Eigen::Index(K));
    Eigen::Map<const Matrix> B(b_k, Eigen::Index(K), Eigen::Index(N));
    Eigen::Map<Matrix> C(c_k, Eigen::Index(M), Eigen::Index(N));
    C.noalias() = A * B;
  }
}

void slice(const float* in, const Dims& d, const std::vector<SliceAxis>& axes, float* out) {
  const size_t rank = d.size();
  if (rank > 6 || axes.size() != rank)
    throw std::invalid_argument("slice: rank above 6");
  // Trailing axes taken whole are one contiguous block for each position
  // of the others: copied as a block, not value by value.
  size_t inner = rank, block = 1;
  while (inner > 0 && axes[inner - 1].start == 0 && axes[inner - 1].step == 1 &&
         axes[inner - 1].count == d[inner - 1])
    block *= d[--inner];
  if (inner == 0) {
    std::memcpy(out, in, block * sizeof(float));
    return;
  }
  size_t stride[6] = {};
  for (size_t i = rank, s = 1; i-- > 0; s *= d[i])
    stride[i] = s;
  // The last axis that is cut is walked in the innermost loop; the axes
  // before it by an odometer, once per row.
  const SliceAxis& last = axes[inner - 1];
  const size_t jump = size_t(last.step) * stride[inner - 1];
  size_t rows = 1, index[6] = {};
  for (size_t i = 0; i + 1 < inner; ++i)
    rows *= axes[i].count;
  for (size_t r = 0; r < rows; ++r) {
    size_t base = size_t(last.start) * stride[inner - 1];
    for (size_t i = 0; i + 1 < inner; ++i)
      base += size_t(axes[i].start + int64_t(index[i]) * axes[i].step) * stride[i];
    const float* src = in + base;
    if (block == 1) {
      for (size_t j = 0; j < last.count; ++j)
        *out++ = src[j * jump];
    } else {
      for (size_t j = 0; j < last.count; ++j, out += block)
        std::memcpy(out, src + j * jump, block * sizeof(float));
    }
    for (size_t i = inner - 1; i-- > 0;) {
      if (++index[i] < axes[i].count)
        break;
      index[i] = 0;
    }
  }
}

void concat(const std::vector<const float*>& ins, const std::vector<Dims>& in_dims, size_t axis,
            float* out) {
  // Each input is outer x (its axis extent x inner) contiguous blocks.
  size_t outer = 1, inner = 1;
  for (size_t i = 0; i < axis; ++i)
    outer *= in_dims[0][i];
  for (size_t i = axis + 1; i < in_dims[0].size(); ++i)
    inner *= in_dims[0][i];
  for (size_t o = 0; o < outer; ++o)
    for (size_t k = 0; k < ins.size(); ++k) {
      const size_t block = in_dims[k][axis] * inner;
      std::memcpy(out, ins[k] + o * block, block * sizeof(float));
      out += block;
    }
}

Dims conv_dims(const Dims& in, const Dims& w, const ConvShape& s, size_t pad_bottom,
               size_t pad_right) {
  if (in.size() != 4 || w.size() != 4)
    throw std::invalid_argument("Conv: input and weights must be 4-D");
  if (s.groups == 0 || in[1] % s.groups != 0 || w[0] % s.groups != 0 || w[1] * s.groups != in[1])
    throw std::invalid_argument("Conv: channels do not match the groups");
  if (s.stride_h == 0 || s.stride_w == 0 || s.dilation_h == 0 || s.dilation_w == 0)
    throw std::invalid_argument("Conv: zero stride or dilation");
  const size_t kh = (w[2] - 1) * s.dilation_h + 1, kw = (w[3] - 1) * s.dilation_w + 1;
  const size_t ih = in[2] + s.pad_top + pad_bottom, iw = in[3] + s.pad_left + pad_right;
  if (ih < kh || iw < kw)
    throw std::invalid_argument("Conv: kernel larger than the padded input");
  return {in[0], w[0], (ih - kh) / s.stride_h + 1, (iw - kw) / s.stride_w + 1};
}

namespace {

// The output columns x in [0, out_w) whose tap x * stride + offset falls
// inside [0, in_w): [from, to), empty when none does.
struct ColumnRange {
  size_t from = 0, to = 0;
};
ColumnRange columns_inside(int64_t offset, size_t stride, size_t in_w, size_t out_w) {
  if (stride == 1) { // without a division: this runs for every tap of every row
    const int64_t from = std::max<int64_t>(0, -offset);
    const int64_t to = std::min<int64_t>(int64_t(out_w), int64_t(in_w) - offset);
    return from < to ? ColumnRange{size_t(from), size_t(to)} : ColumnRange{};
  }
  const auto s = int64_t(stride);
  // x * s + offset >= 0  <=>  x >= ceil(-offset / s);  x * s + offset <= in_w - 1.
  const int64_t from = offset >= 0 ? 0 : (-offset + s - 1) / s;
  const int64_t last = int64_t(in_w) - 1 - offset;
  if (last < 0)
    return {};
  const int64_t to = std::min<int64_t>(int64_t(out_w), last / s + 1);
  return from < to ? ColumnRange{size_t(from), size_t(to)} : ColumnRange{};
}

} // namespace

void conv2d(const float* in, const Dims& id, const float* w, const Dims& wd, const float* bias,
            const ConvShape& s, float* out, const Dims& od) {
  const size_t N = id[0], C = id[1], H = id[2], W = id[3];
  const size_t O = wd[0], CG = wd[1], KH = wd[2], KW = wd[3];
  const size_t OH = od[2], OW = od[3], OG = O / s.groups;
  // Each output value sums bias, then its taps in the order (channel, ky, kx),
  // skipping those in the padding: the order of a loop per output value, so
  // the sums are the same to the bit. The loop runs over an output row
  // instead, over the columns where a tap is inside, which the compiler
  // vectorises when the stride is 1 (NanoTrack v3's correlations: 96
  // channels, 4 x 4 kernels of runtime weights, on 16 x 16).
  for (size_t n = 0; n < N; ++n)
    for (size_t o = 0; o < O; ++o) {
      const size_t g = o / OG;
      float* plane_out = out + (n * O + o) * OH * OW;
      std::fill_n(plane_out, OH * OW, bias ? bias[o] : 0.0f);
      for (size_t y = 0; y < OH; ++y) {
        float* row_out = plane_out + y * OW;
        for (size_t c = 0; c < CG; ++c) {
          const float* plane = in + (n * C + g * CG + c) * H * W;
          const float* kernel = w + (o * CG + c) * KH * KW;
          for (size_t ky = 0; ky < KH; ++ky) {
            const int64_t iy = int64_t(y * s.stride_h + ky * s.dilation_h) - int64_t(s.pad_top);
            if (iy < 0 || iy >= int64_t(H))
              continue;
            const float* row_in = plane + size_t(iy) * W;
            for (size_t kx = 0; kx < KW; ++kx) {
              const float k = kernel[ky * KW + kx];
              const int64_t offset = int64_t(kx * s.dilation_w) - int64_t(s.pad_left);
              const ColumnRange r = columns_inside(offset, s.stride_w, W, OW);
              if (r.from >= r.to)
                continue;
              if (s.stride_w == 1) {
                const float* src = row_in + (int64_t(r.from) + offset);
                float* dst = row_out + r.from;
                for (size_t x = 0; x < r.to - r.from; ++x)
                  dst[x] += src[x] * k;
              } else {
                for (size_t x = r.from; x < r.to; ++x)
                  row_out[x] += row_in[int64_t(x * s.stride_w) + offset] * k;
              }
            }
          }
        }
      }
    }
}

void exp(const float* in, size_t n, float* out) {
  for (size_t i = 0; i < n; ++i)
    out[i] = std::exp(in[i]);
}

} // namespace motiontrack::host
