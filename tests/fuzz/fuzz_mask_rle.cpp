// libFuzzer target: the mask run-length codec of the DDS tracks
// (server/dds_bridge.h). The input gives a mask size (1..256 each way) and
// run lengths; decoding them must not crash or overrun, and the decoded mask
// must encode to runs that decode to the same mask (the codec round trip).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "server/dds_bridge.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2)
    return 0;
  const int width = 1 + data[0], height = 1 + data[1];
  std::vector<uint32_t> counts((size - 2) / 4);
  if (!counts.empty())
    std::memcpy(counts.data(), data + 2, counts.size() * 4);
  const cv::Mat mask = motiontrack::rle_decode(counts, width, height);
  if (mask.cols != width || mask.rows != height || mask.type() != CV_8U)
    std::abort();
  const cv::Mat again = motiontrack::rle_decode(motiontrack::rle_encode(mask), width, height);
  if (cv::countNonZero(mask != again) != 0)
    std::abort(); // the round trip changed the mask
  return 0;
}
