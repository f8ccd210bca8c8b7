// Walks the model in the protobuf wire format (pipeline/detect/onnx/protobuf_wire.h).
// Only the few ONNX fields the rewrite touches are named here; every other field is
// copied byte for byte, so the result differs from the input only in the
// rewritten Clip nodes (and the lengths of the messages that hold them).
#include "pipeline/detect/onnx/clip_rewrite.h"

#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <string_view>
#include <vector>

#include "pipeline/detect/onnx/protobuf_wire.h"

namespace motiontrack {
namespace {

using namespace wire;

// ONNX field numbers (onnx.proto3).
constexpr uint32_t kModelGraph = 7;
constexpr uint32_t kGraphNode = 1, kGraphInitializer = 5;
constexpr uint32_t kNodeInput = 1, kNodeOutput = 2, kNodeName = 3, kNodeOpType = 4,
                   kNodeAttribute = 5, kNodeDomain = 7;
constexpr uint32_t kAttrName = 1, kAttrF = 2, kAttrT = 5, kAttrType = 20;
constexpr uint32_t kTensorDims = 1, kTensorDataType = 2, kTensorFloatData = 4, kTensorName = 8,
                   kTensorRawData = 9;
constexpr uint64_t kTensorFloat = 1;    // TensorProto.DataType.FLOAT
constexpr uint64_t kAttributeFloat = 1; // AttributeProto.AttributeType.FLOAT

std::string float_attribute(std::string_view name, float value) {
  std::string a;
  write_bytes(a, kAttrName, name);
  write_tag(a, kAttrF, kFixed32);
  char le[4];
  std::memcpy(le, &value, 4); // little-endian hosts only, as ONNX's own readers
  a.append(le, 4);
  write_tag(a, kAttrType, kVarint);
  write_varint(a, kAttributeFloat);
  return a;
}

// A TensorProto holding exactly one float, or nothing.
bool scalar_float(std::string_view tensor, float& out) {
  const auto fields = parse(tensor);
  uint64_t type = 0, elements = 1;
  std::string_view data;
  for (const Field& f : fields) {
    if (f.number == kTensorDataType && f.wire == kVarint)
      type = f.varint;
    else if (f.number == kTensorDims && f.wire == kVarint)
      elements *= f.varint;
    else if (f.number == kTensorDims && f.wire == kBytes) { // packed dims
      size_t pos = 0;
      while (pos < f.value.size())
        elements *= read_varint(f.value, pos);
    } else if ((f.number == kTensorRawData && f.wire == kBytes) ||
               (f.number == kTensorFloatData && (f.wire == kBytes || f.wire == kFixed32)))
      data = f.value;
  }
  if (type != kTensorFloat || elements != 1 || data.size() != 4)
    return false;
  std::memcpy(&out, data.data(), 4);
  return true;
}

using Constants = std::map<std::string, float, std::less<>>;

// Scalar float constants by name: initialisers and Constant nodes' outputs.
Constants collect_constants(const std::vector<Field>& graph) {
  Constants constants;
  float v = 0;
  for (const Field& f : graph) {
    if (f.number == kGraphInitializer && f.wire == kBytes) {
      const auto t = parse(f.value);
      if (scalar_float(f.value, v))
        constants.emplace(std::string(first_bytes(t, kTensorName)), v);
    } else if (f.number == kGraphNode && f.wire == kBytes) {
      const auto node = parse(f.value);
      if (first_bytes(node, kNodeOpType) != "Constant")
        continue;
      for (const Field& a : node) {
        if (a.number != kNodeAttribute || a.wire != kBytes)
          continue;
        const auto attr = parse(a.value);
        if (first_bytes(attr, kAttrName) == "value" && scalar_float(first_bytes(attr, kAttrT), v))
          constants.emplace(std::string(first_bytes(node, kNodeOutput)), v);
      }
    }
  }
  return constants;
}

// The node re-serialised in the attribute form, or "" to keep it as it is.
std::string rewrite_node(std::string_view bytes, const Constants& constants) {
  const auto node = parse(bytes);
  const std::string_view domain = first_bytes(node, kNodeDomain);
  if (first_bytes(node, kNodeOpType) != "Clip" || !(domain.empty() || domain == "ai.onnx"))
    return {};
  std::vector<std::string_view> inputs;
  for (const Field& f : node)
    if (f.number == kNodeInput && f.wire == kBytes)
      inputs.push_back(f.value);
  if (inputs.size() <= 1)
    return {};
  if (inputs.size() > 3)
    throw OnnxRewriteError("ONNX model: Clip node '" + std::string(first_bytes(node, kNodeName)) +
                           "' has " + std::to_string(inputs.size()) + " inputs (at most 3)");

  std::string attributes;
  const char* names[] = {"min", "max"};
  for (size_t i = 1; i < inputs.size(); ++i) {
    if (inputs[i].empty())
      continue; // an omitted bound: unbounded on that side
    const auto it = constants.find(inputs[i]);
    if (it == constants.end())
      throw OnnxRewriteError("ONNX model: Clip node '" + std::string(first_bytes(node, kNodeName)) +
                             "': its " + names[i - 1] + " '" + std::string(inputs[i]) +
                             "' is not a constant float scalar");
    std::string a = float_attribute(names[i - 1], it->second);
    write_bytes(attributes, kNodeAttribute, a);
  }

  // Fields in their order; the attributes go where field 5 belongs, so that
  // a writer that orders fields by number would produce the same bytes.
  std::string out;
  bool placed = false;
  int input_index = 0;
  for (const Field& f : node) {
    if (!placed && f.number >= kNodeAttribute) {
      out += attributes;
      placed = true;
    }
    if (f.number == kNodeInput && f.wire == kBytes && input_index++ > 0)
      continue;
    out.append(f.whole);
  }
  if (!placed)
    out += attributes;
  return out;
}

} // namespace

ClipRewrite rewrite_clip_as_attributes(const std::string& model) try {
  ClipRewrite result;
  const auto top = parse(model);
  for (const Field& f : top) {
    if (f.number != kModelGraph || f.wire != kBytes) {
      result.model.append(f.whole);
      continue;
    }
    const auto graph = parse(f.value);
    const Constants constants = collect_constants(graph);
    std::string g;
    g.reserve(f.value.size());
    for (const Field& gf : graph) {
      std::string node;
      if (gf.number == kGraphNode && gf.wire == kBytes)
        node = rewrite_node(gf.value, constants);
      if (node.empty()) {
        g.append(gf.whole);
      } else {
        write_bytes(g, kGraphNode, node);
        ++result.rewritten;
      }
    }
    write_bytes(result.model, kModelGraph, g);
  }
  return result;
} catch (const wire::FormatError& e) {
  throw OnnxRewriteError(std::string("ONNX model: ") + e.what());
}

} // namespace motiontrack
