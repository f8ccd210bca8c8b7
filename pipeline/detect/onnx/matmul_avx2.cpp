// The AVX2 body of host::matmul. This file alone is compiled with -mavx2 and
// includes no C++ library header (see grey_halve_avx2.cpp for why). Called
// only after a runtime check (host_ops.cpp).
#include "pipeline/detect/onnx/matmul_kernels.h"

#include <immintrin.h>

namespace motiontrack::host::matmul_detail {

namespace {

// Rows [row, row + R) of c, columns [col, col + 8 V): R x V accumulators of
// 8 floats each, kept in registers over the whole of k.
template <int R, int V>
void block(const float* a, const float* b, float* c, size_t n, size_t k, size_t row, size_t col) {
  __m256 acc[R][V];
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < V; ++v)
      acc[r][v] = _mm256_setzero_ps();
  for (size_t i = 0; i < k; ++i) {
    __m256 bv[V];
    for (int v = 0; v < V; ++v)
      bv[v] = _mm256_loadu_ps(b + i * n + col + 8 * size_t(v));
    for (int r = 0; r < R; ++r) {
      const __m256 av = _mm256_set1_ps(a[(row + size_t(r)) * k + i]);
      for (int v = 0; v < V; ++v) // a product, rounded, then a sum: never an FMA
        acc[r][v] = _mm256_add_ps(acc[r][v], _mm256_mul_ps(av, bv[v]));
    }
  }
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < V; ++v)
      _mm256_storeu_ps(c + (row + size_t(r)) * n + col + 8 * size_t(v), acc[r][v]);
}

// The columns past the last multiple of 8, one value at a time, in the same order.
void tail(const float* a, const float* b, float* c, size_t n, size_t k, size_t row, size_t col) {
  for (size_t j = col; j < n; ++j) {
    float sum = 0.0f;
    for (size_t i = 0; i < k; ++i) {
      const float product = a[row * k + i] * b[i * n + j];
      sum += product;
    }
    c[row * n + j] = sum;
  }
}

} // namespace

void matmul_avx2(const float* a, const float* b, float* c, size_t m, size_t n, size_t k) {
  const size_t n16 = n / 16 * 16, n8 = n / 8 * 8;
  size_t row = 0;
  for (; row + 4 <= m; row += 4) {
    for (size_t col = 0; col < n16; col += 16)
      block<4, 2>(a, b, c, n, k, row, col);
    if (n8 > n16)
      block<4, 1>(a, b, c, n, k, row, n16);
    for (size_t r = row; r < row + 4; ++r)
      tail(a, b, c, n, k, r, n8);
  }
  for (; row < m; ++row) {
    for (size_t col = 0; col < n8; col += 8)
      block<1, 1>(a, b, c, n, k, row, col);
    tail(a, b, c, n, k, row, n8);
  }
}

} // namespace motiontrack::host::matmul_detail
