// Which of our AVX2 kernels may run: built (x86-64 with GCC or Clang:
// MOTIONTRACK_AVX2_KERNELS, pipeline/CMakeLists.txt) and the CPU has AVX2.
// The kernels live in files of their own, *_avx2.cpp, built for AVX2 and
// called only when this says so; without, their callers take OpenCV's way or
// a portable loop, with the same results.
#pragma once

namespace motiontrack {

bool cpu_has_avx2();

} // namespace motiontrack
