// An ONNX graph turned into XNNPACK runtimes: runs of nodes XNNPACK can do
// (with MaxPool, and a nearest-neighbour Resize by an integer factor as a
// depthwise deconvolution) become one XNNPACK subgraph each; the few it
// cannot (MatMul of two runtime tensors, Transpose, Slice, Concat, Exp, a
// Conv whose weights are computed) run on the host between them
// (host_ops.h). Built once, run many times: every buffer is allocated at
// build time.
//
// Layout: XNNPACK wants 4-D tensors channels-last. Inputs and outputs of
// rank 4 are therefore NHWC ([N, H, W, C] in memory for ONNX's [N, C, H, W]);
// others are plain row-major. Inside, values move between layouts only
// where a host op or an XNNPACK run needs the other one; Slice and Concat,
// which only move values, run in whichever layout their input has.
//
// Precision: fp32, or signed 8 bits where the caller gives every value's
// calibrated range (int8.h): a node XNNPACK can run in 8 bits (convolution,
// fully connected, add, multiply, pooling, clamp, reshape, hard sigmoid)
// then does, with per-channel weight scales; the rest (HardSwish, the host
// ops) stays fp32 and values are converted where the two meet. Inputs and
// outputs stay fp32 either way.
//
// Threading: one program per thread. No thread pool: the live pipeline's
// workers are the parallelism.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/detect/onnx/int8.h"
#include "pipeline/detect/onnx/onnx_graph.h"

namespace motiontrack {

// The graph cannot be run: an operator or attribute the converter does not
// know, named with its node; or XNNPACK refused something.
struct XnnpackError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// True when this build has XNNPACK and it initialises on this CPU; `why`
// says why not otherwise.
bool xnnpack_available(std::string* why = nullptr);

struct XnnpackOptions {
  // Run in 8 bits where these ranges cover a node's values (copied).
  const int8::Ranges* int8 = nullptr;
  // Keep every computed value readable through value(), for calibration
  // (slower: XNNPACK may fuse nothing).
  bool expose_values = false;
};

class XnnpackProgram {
public:
  using Options = XnnpackOptions;
  // `input_dims` overrides the graph's declared input shapes (ONNX order,
  // e.g. {1, 3, 127, 127}); inputs not named keep theirs. The program keeps
  // its own copy of the weights: the graph may go once it is built.
  explicit XnnpackProgram(const onnx::Graph& graph,
                          const std::map<std::string, std::vector<size_t>>& input_dims = {},
                          const Options& options = {});
  ~XnnpackProgram();
  XnnpackProgram(const XnnpackProgram&) = delete;
  XnnpackProgram& operator=(const XnnpackProgram&) = delete;

  struct Tensor {
    float* data = nullptr;
    std::vector<size_t> dims; // ONNX order; rank-4 data is NHWC in memory
    size_t size() const;
  };
  // Where to write an input before run(), and where to read an output
  // after. Throws std::out_of_range for a name the graph does not have.
  Tensor input(std::string_view name);
  Tensor output(std::string_view name) const;

  void run();

  // With expose_values: the names of the inputs and of every computed
  // value, and a value after run() (empty Tensor for a name not kept).
  std::vector<std::string> value_names() const;
  Tensor value(std::string_view name) const;
  // How many nodes run in 8 bits (0 in fp32).
  int int8_nodes() const;

  // "3 XNNPACK runtimes (52 nodes), 14 host steps": for logs and tests.
  std::string summary() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Calibration: widen `ranges` to hold every value of the last run of a
// program built with expose_values (non-finite values are skipped).
void widen_ranges(const XnnpackProgram& exposed, int8::Ranges& ranges);

// The ranges every value of the graph takes over `runs` runs, `fill(p, k)`
// writing run k's inputs into p (inputs left as they are stay zeros).
int8::Ranges calibrate(const onnx::Graph& graph,
                       const std::map<std::string, std::vector<size_t>>& input_dims, int runs,
                       const std::function<void(XnnpackProgram&, int)>& fill);

} // namespace motiontrack
