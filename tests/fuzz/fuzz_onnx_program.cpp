// libFuzzer target: an ONNX model read (onnx_graph) and converted to an
// XNNPACK program (xnnpack_program), then run once on zeros; then the same
// model calibrated on that run (every value exposed) and converted again in
// 8 bits, and run. Input is converted or refused with a FormatError or an
// XnnpackError naming the problem; nothing else may escape, and nothing may
// crash, hang or allocate without bound.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pipeline/detect/onnx/onnx_graph.h"
#include "pipeline/detect/onnx/protobuf_wire.h"
#include "pipeline/detect/onnx/xnnpack_program.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace motiontrack;
  try {
    const onnx::Graph g =
        onnx::read_graph(std::string_view(reinterpret_cast<const char*>(data), size));
    XnnpackProgram program(g);
    program.run();
    const int8::Ranges ranges = calibrate(g, {}, 1, [](XnnpackProgram&, int) {});
    XnnpackProgram::Options eight_bits;
    eight_bits.int8 = &ranges;
    XnnpackProgram quantised(g, {}, eight_bits);
    quantised.run();
  } catch (const wire::FormatError&) {
  } catch (const XnnpackError&) {
  }
  return 0;
}
