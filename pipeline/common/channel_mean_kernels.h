// Internals of bgr_mean, shared by its portable and AVX2 files. Plain C
// types only: channel_mean_avx2.cpp must not include a library header.
#pragma once

#include <cstddef>
#include <cstdint>

namespace motiontrack::channel_mean_detail {

// Adds the sums of each channel of `bytes` interleaved 3-channel bytes
// (bytes a multiple of 3, the first byte channel 0) to sums[0..2], over
// the first (bytes / 96) * 96 bytes; returns how many it summed. Needs
// AVX2: call it only after checking.
size_t add_channel_sums_avx2(const unsigned char* p, size_t bytes, uint64_t sums[3]);

} // namespace motiontrack::channel_mean_detail
