// libFuzzer target: the image header reader that a folder source consults
// before decoding (PNG, JPEG, BMP, PPM/PGM). Any bytes give a size or
// nullopt, never a read past the input.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pipeline/live/sources/image_header.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // A copy of exactly `size` bytes, so that ASan sees any read past them.
  const std::vector<uint8_t> bytes(data, data + size);
  const auto s = motiontrack::live::image_header_size(bytes.data(), bytes.size());
  if (s && (s->width <= 0 || s->height <= 0))
    __builtin_trap();
  return 0;
}
