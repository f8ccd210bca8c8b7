// Internals of OrbFeatures::describe, shared by its portable and AVX2
// files. Plain C types only: orb_descriptor_avx2.cpp must not include a
// library header.
#pragma once

namespace motiontrack::orb_descriptor_detail {

constexpr int kPoints = 512; // 256 pairs: a 32-byte descriptor

// One keypoint's descriptor: pattern point i (px[i], py[i]) rotated by
// (a, b) = (cos, sin) of its angle and rounded to a pixel about `centre`
// (`step` bytes a row); bit q of byte i is whether point 16 i + 2 q is
// darker than point 16 i + 2 q + 1. The portable loop (orb_features.cpp),
// and the same with AVX2, to be called only after checking.
void describe_portable(const unsigned char* centre, int step, float a, float b, const float* px,
                       const float* py, unsigned char* desc);
void describe_avx2(const unsigned char* centre, int step, float a, float b, const float* px,
                   const float* py, unsigned char* desc);

} // namespace motiontrack::orb_descriptor_detail
