// An ONNX model read into plain structs: the nodes in file order (ONNX
// requires topological order), the constant tensors (initialisers and
// Constant nodes' values) and the graph's inputs and outputs with their
// shapes. Only what a converter to another runtime needs; unknown fields
// are skipped. Bounded: at most 64 Ki nodes and 64 M constant elements.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace motiontrack::onnx {

struct Tensor {
  std::vector<int64_t> dims;
  std::vector<float> floats; // FLOAT tensors
  std::vector<int64_t> ints; // INT64 / INT32 tensors (shapes, axes, indices)
  bool is_float = false;
  int64_t elements() const;
};

struct Attribute {
  float f = 0;
  int64_t i = 0;
  std::string s;
  std::vector<float> floats;
  std::vector<int64_t> ints;
  Tensor t;
};

struct Node {
  std::string name, op_type;
  std::vector<std::string> inputs, outputs; // "" for an omitted optional input
  std::map<std::string, Attribute, std::less<>> attributes;

  bool has(std::string_view attribute) const { return attributes.count(attribute) > 0; }
  // Attribute values, or the fallback when the node does not have it.
  int64_t attr_i(std::string_view name, int64_t fallback) const;
  float attr_f(std::string_view name, float fallback) const;
  std::vector<int64_t> attr_ints(std::string_view name, std::vector<int64_t> fallback) const;
};

struct ValueInfo {
  std::string name;
  std::vector<int64_t> dims; // -1 where the file gives a symbolic or no size
};

struct Graph {
  std::vector<Node> nodes;
  std::map<std::string, Tensor, std::less<>> constants;
  std::vector<ValueInfo> inputs; // initialisers listed as inputs are left out
  std::vector<ValueInfo> outputs;
  int64_t opset = 0; // of the default domain
};

// Throws wire::FormatError naming what is wrong when the bytes are not an
// ONNX model this reader understands (a tensor of another element type, a
// size that does not match its data, more than the bounds above).
Graph read_graph(std::string_view model_bytes);

} // namespace motiontrack::onnx
