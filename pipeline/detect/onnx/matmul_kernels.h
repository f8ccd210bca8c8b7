// Internals of host::matmul, shared by its portable and AVX2 files. Plain C
// types only: matmul_avx2.cpp must not include a library header.
#pragma once

#include <cstddef>

namespace motiontrack::host::matmul_detail {

// c [m, n] = a [m, k] b [k, n], all dense row-major. Every value is summed
// from zero over k in order, each product rounded before it is added (no
// fused multiply-add): the order of Eigen's product when k fits one of its
// blocks, so for NanoTrack's correlations ([64, 48] x [48, 256], [64, 96] x
// [96, 256]) the values are Eigen's to the bit (test
// HostOps.MatMulKernelGivesEigensSums). Needs AVX2: call it only after
// checking (cpu_features.h).
void matmul_avx2(const float* a, const float* b, float* c, size_t m, size_t n, size_t k);

} // namespace motiontrack::host::matmul_detail
