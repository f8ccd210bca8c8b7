// Internals of grey_halved, shared by its portable and AVX2 files. Plain C
// types only: grey_halve_avx2.cpp must not include a library header.
#pragma once

namespace motiontrack::grey_halve_detail {

// OpenCV 4's BGR2GRAY for 8 bits: Rec. 601 weights in 15-bit fixed point
// (they sum to 2^15), rounded; imgproc's color_rgb.simd.hpp, BY15, GY15,
// RY15 and gray_shift. Not the 14-bit B2Y, G2Y, R2Y of its other
// conversions: those differ in 1 of about 16,000 colours (the exhaustive
// test GreyHalved.GreysEveryColourAsOpenCvDoes).
constexpr int kShift = 15, kB = 3735, kG = 19235, kR = 9798;

// One output row from BGR input rows a and b (b the row after a: their
// distance is the stride): the 2x2 means of the grey.
// Fills the first (out_cols & ~15) outputs and returns how many it filled;
// the caller does the rest. Needs AVX2: call it only after checking.
int halve_rows_avx2(const unsigned char* a, const unsigned char* b, unsigned char* out,
                    int out_cols);

} // namespace motiontrack::grey_halve_detail
