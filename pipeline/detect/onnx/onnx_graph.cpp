#include "pipeline/detect/onnx/onnx_graph.h"

#include <cstring>

#include "pipeline/detect/onnx/protobuf_wire.h"

namespace motiontrack::onnx {
namespace {

using namespace wire;

// Field numbers of onnx.proto3.
constexpr uint32_t kModelGraph = 7, kModelOpset = 8;
constexpr uint32_t kOpsetDomain = 1, kOpsetVersion = 2;
constexpr uint32_t kGraphNode = 1, kGraphInitializer = 5, kGraphInput = 11, kGraphOutput = 12;
constexpr uint32_t kNodeInput = 1, kNodeOutput = 2, kNodeName = 3, kNodeOpType = 4,
                   kNodeAttribute = 5, kNodeDomain = 7;
constexpr uint32_t kAttrName = 1, kAttrF = 2, kAttrI = 3, kAttrS = 4, kAttrT = 5, kAttrFloats = 7,
                   kAttrInts = 8;
constexpr uint32_t kTensorDims = 1, kTensorDataType = 2, kTensorFloatData = 4, kTensorInt32Data = 5,
                   kTensorInt64Data = 7, kTensorName = 8, kTensorRawData = 9;
constexpr uint32_t kValueName = 1, kValueType = 2, kTypeTensor = 1, kTensorTypeShape = 2,
                   kShapeDim = 1, kDimValue = 1;
constexpr uint64_t kFloat = 1, kInt32 = 6, kInt64 = 7;

constexpr size_t kMaxNodes = 64 * 1024;
constexpr int64_t kMaxConstantElements = 64 * 1024 * 1024;
constexpr size_t kMaxDims = 8;

std::string text(std::string_view v) {
  return std::string(v);
}

// A repeated varint field, packed (one bytes field) or not (one per value).
void append_varints(const Field& f, std::vector<int64_t>& out) {
  if (f.wire == kVarint) {
    out.push_back(static_cast<int64_t>(f.varint));
  } else if (f.wire == kBytes) {
    size_t pos = 0;
    while (pos < f.value.size())
      out.push_back(static_cast<int64_t>(read_varint(f.value, pos)));
  } else {
    throw FormatError("ONNX: a list of integers with wire type " + std::to_string(f.wire));
  }
}

void append_floats(const Field& f, std::vector<float>& out) {
  if ((f.wire != kBytes && f.wire != kFixed32) || f.value.size() % 4 != 0)
    throw FormatError("ONNX: a list of floats that is not a multiple of 4 bytes");
  const size_t n = f.value.size() / 4;
  if (n == 0)
    return; // an empty list: memcpy into an empty vector's null data() is undefined
  const size_t at = out.size();
  out.resize(at + n);
  std::memcpy(out.data() + at, f.value.data(), n * 4); // little-endian hosts, as ONNX's readers
}

Tensor read_tensor(std::string_view bytes, std::string* name) {
  Tensor t;
  uint64_t type = 0;
  std::string_view raw;
  bool have_raw = false;
  for (const Field& f : parse(bytes)) {
    switch (f.number) {
    case kTensorDims:
      append_varints(f, t.dims);
      break;
    case kTensorDataType:
      type = f.varint;
      break;
    case kTensorFloatData:
      append_floats(f, t.floats);
      break;
    case kTensorInt32Data:
    case kTensorInt64Data:
      append_varints(f, t.ints);
      break;
    case kTensorName:
      if (name)
        *name = text(f.value);
      break;
    case kTensorRawData:
      raw = f.value, have_raw = true;
      break;
    default:
      break;
    }
  }
  if (t.dims.size() > kMaxDims)
    throw FormatError("ONNX: tensor with " + std::to_string(t.dims.size()) + " dimensions");
  int64_t n = 1;
  for (int64_t d : t.dims) {
    if (d < 0 || d > kMaxConstantElements || n * d > kMaxConstantElements)
      throw FormatError("ONNX: tensor size out of bounds");
    n *= d;
  }
  if (type == kFloat) {
    t.is_float = true;
    if (have_raw) {
      if (raw.size() != size_t(n) * 4)
        throw FormatError("ONNX: float tensor of " + std::to_string(n) + " elements holds " +
                          std::to_string(raw.size()) + " bytes");
      t.floats.resize(size_t(n));
      std::memcpy(t.floats.data(), raw.data(), raw.size());
    }
    if (int64_t(t.floats.size()) != n)
      throw FormatError("ONNX: float tensor size does not match its data");
  } else if (type == kInt64 || type == kInt32) {
    if (have_raw) {
      const size_t width = type == kInt64 ? 8 : 4;
      if (raw.size() != size_t(n) * width)
        throw FormatError("ONNX: integer tensor size does not match its data");
      t.ints.resize(size_t(n));
      for (size_t i = 0; i < size_t(n); ++i) {
        if (width == 8) {
          std::memcpy(&t.ints[i], raw.data() + 8 * i, 8);
        } else {
          int32_t v;
          std::memcpy(&v, raw.data() + 4 * i, 4);
          t.ints[i] = v;
        }
      }
    }
    if (int64_t(t.ints.size()) != n)
      throw FormatError("ONNX: integer tensor size does not match its data");
  } else {
    throw FormatError("ONNX: tensor of element type " + std::to_string(type) +
                      " (only float and integers are read)");
  }
  return t;
}

Attribute read_attribute(std::string_view bytes, std::string& name) {
  Attribute a;
  for (const Field& f : parse(bytes)) {
    switch (f.number) {
    case kAttrName:
      name = text(f.value);
      break;
    case kAttrF:
      if (f.wire != kFixed32)
        throw FormatError("ONNX: attribute float with wire type " + std::to_string(f.wire));
      std::memcpy(&a.f, f.value.data(), 4);
      break;
    case kAttrI:
      a.i = static_cast<int64_t>(f.varint);
      break;
    case kAttrS:
      a.s = text(f.value);
      break;
    case kAttrT:
      a.t = read_tensor(f.value, nullptr);
      break;
    case kAttrFloats:
      append_floats(f, a.floats);
      break;
    case kAttrInts:
      append_varints(f, a.ints);
      break;
    default:
      break;
    }
  }
  return a;
}

Node read_node(std::string_view bytes) {
  Node n;
  for (const Field& f : parse(bytes)) {
    if (f.wire != kBytes)
      continue;
    switch (f.number) {
    case kNodeInput:
      n.inputs.push_back(text(f.value));
      break;
    case kNodeOutput:
      n.outputs.push_back(text(f.value));
      break;
    case kNodeName:
      n.name = text(f.value);
      break;
    case kNodeOpType:
      n.op_type = text(f.value);
      break;
    case kNodeAttribute: {
      std::string name;
      Attribute a = read_attribute(f.value, name);
      n.attributes[name] = std::move(a);
      break;
    }
    case kNodeDomain:
      if (!f.value.empty() && f.value != "ai.onnx")
        throw FormatError("ONNX: node '" + n.name + "' is of domain '" + text(f.value) +
                          "' (only the default domain is read)");
      break;
    default:
      break;
    }
  }
  return n;
}

ValueInfo read_value_info(std::string_view bytes) {
  ValueInfo v;
  for (const Field& f : parse(bytes)) {
    if (f.number == kValueName && f.wire == kBytes)
      v.name = text(f.value);
    if (f.number != kValueType || f.wire != kBytes)
      continue;
    const std::string_view tensor = first_bytes(parse(f.value), kTypeTensor);
    const std::string_view shape = first_bytes(parse(tensor), kTensorTypeShape);
    for (const Field& d : parse(shape)) {
      if (d.number != kShapeDim || d.wire != kBytes)
        continue;
      int64_t size = -1;
      for (const Field& x : parse(d.value))
        if (x.number == kDimValue && x.wire == kVarint)
          size = static_cast<int64_t>(x.varint);
      v.dims.push_back(size);
      if (v.dims.size() > kMaxDims)
        throw FormatError("ONNX: value '" + v.name + "' has too many dimensions");
    }
  }
  return v;
}

} // namespace

int64_t Tensor::elements() const {
  int64_t n = 1;
  for (int64_t d : dims)
    n *= d;
  return n;
}

int64_t Node::attr_i(std::string_view name, int64_t fallback) const {
  const auto it = attributes.find(name);
  return it == attributes.end() ? fallback : it->second.i;
}

float Node::attr_f(std::string_view name, float fallback) const {
  const auto it = attributes.find(name);
  return it == attributes.end() ? fallback : it->second.f;
}

std::vector<int64_t> Node::attr_ints(std::string_view name, std::vector<int64_t> fallback) const {
  const auto it = attributes.find(name);
  return it == attributes.end() ? fallback : it->second.ints;
}

Graph read_graph(std::string_view model_bytes) {
  Graph g;
  std::string_view graph;
  for (const Field& f : parse(model_bytes)) {
    if (f.number == kModelGraph && f.wire == kBytes)
      graph = f.value;
    if (f.number == kModelOpset && f.wire == kBytes) {
      std::string_view domain;
      int64_t version = 0;
      for (const Field& o : parse(f.value)) {
        if (o.number == kOpsetDomain && o.wire == kBytes)
          domain = o.value;
        if (o.number == kOpsetVersion && o.wire == kVarint)
          version = static_cast<int64_t>(o.varint);
      }
      if (domain.empty() || domain == "ai.onnx")
        g.opset = version;
    }
  }
  if (graph.empty())
    throw FormatError("ONNX: the model has no graph");

  int64_t constant_elements = 0;
  auto add_constant = [&](std::string name, Tensor t) {
    constant_elements += t.elements();
    if (constant_elements > kMaxConstantElements)
      throw FormatError("ONNX: more than " + std::to_string(kMaxConstantElements) +
                        " constant elements");
    g.constants[std::move(name)] = std::move(t);
  };
  std::vector<ValueInfo> listed_inputs;
  for (const Field& f : parse(graph)) {
    if (f.wire != kBytes)
      continue;
    if (f.number == kGraphNode) {
      if (g.nodes.size() >= kMaxNodes)
        throw FormatError("ONNX: more than " + std::to_string(kMaxNodes) + " nodes");
      Node n = read_node(f.value);
      if (n.op_type == "Constant") {
        const auto value = n.attributes.find("value");
        if (value == n.attributes.end() || n.outputs.size() != 1)
          throw FormatError("ONNX: Constant node '" + n.name + "' without a tensor value");
        add_constant(n.outputs[0], std::move(value->second.t));
        continue;
      }
      g.nodes.push_back(std::move(n));
    } else if (f.number == kGraphInitializer) {
      std::string name;
      Tensor t = read_tensor(f.value, &name);
      add_constant(std::move(name), std::move(t));
    } else if (f.number == kGraphInput) {
      listed_inputs.push_back(read_value_info(f.value));
    } else if (f.number == kGraphOutput) {
      g.outputs.push_back(read_value_info(f.value));
    }
  }
  for (ValueInfo& v : listed_inputs)
    if (!g.constants.count(v.name))
      g.inputs.push_back(std::move(v));
  return g;
}

} // namespace motiontrack::onnx
