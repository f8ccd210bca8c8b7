// OpenCV 4.6's ONNX importer accepts Clip only in its opset-6 form (min and
// max as attributes); NanoTrack's upstream heads (opset 14) give them as
// inputs. This rewrites such nodes in memory, in the protobuf wire format,
// so that the upstream files can be shipped unchanged and still load.
#pragma once

#include <stdexcept>
#include <string>

namespace motiontrack {

struct OnnxRewriteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct ClipRewrite {
  std::string model; // the serialised ModelProto, ready for cv::dnn::readNetFromONNX
  int rewritten = 0; // Clip nodes turned into the attribute form
};

// Every Clip node with more than one input gets its min and max (constant
// scalars: graph initialisers or Constant nodes) as float attributes and
// keeps only its data input; every other byte of the model is kept. An
// omitted bound ("" input) stays unbounded. Throws OnnxRewriteError, naming
// the node, when the bytes are not a well-formed model or a bound is not a
// constant float scalar.
ClipRewrite rewrite_clip_as_attributes(const std::string& model);

} // namespace motiontrack
