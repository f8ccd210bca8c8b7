// libFuzzer target: the in-memory Clip rewrite of a model file (protobuf wire
// format). Input is rewritten or refused with an OnnxRewriteError; a result
// must read again and have nothing left to rewrite.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "pipeline/detect/onnx/clip_rewrite.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto r = motiontrack::rewrite_clip_as_attributes(
        std::string(reinterpret_cast<const char*>(data), size));
    const auto again = motiontrack::rewrite_clip_as_attributes(r.model);
    if (again.rewritten != 0 || again.model != r.model)
      std::abort(); // the rewrite is not idempotent
  } catch (const motiontrack::OnnxRewriteError&) {
  }
  return 0;
}
