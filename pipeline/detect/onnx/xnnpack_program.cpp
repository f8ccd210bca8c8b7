#include "pipeline/detect/onnx/xnnpack_program.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <optional>
#include <set>

#include <xnnpack.h>

#include "pipeline/detect/onnx/host_ops.h"

namespace motiontrack {
namespace {

using host::Dims;
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr size_t kPadFloats = XNN_EXTRA_BYTES / sizeof(float) + 1;
// Bounds on what a model can make the program allocate: one value, and all
// buffers together (a hostile model must not exhaust memory or time).
// NanoTrack v2 and v3 need under 16 MiB in all; four times that is enough,
// and larger bounds let a 1 KB model the fuzzer found (one 2448 x 2448
// MatMul) cost seconds of CPU.
constexpr size_t kMaxValueElements = size_t(1) << 22; // 16 MiB of floats
constexpr size_t kMaxTotalElements = size_t(1) << 24; // 64 MiB
// And on the work one run asks for, in multiply-adds (an elementwise op
// counts one per output value): memory alone does not bound time, since a
// 1 KB model the fuzzer found chained host MatMuls whose inner dimension
// made one run take seconds within the memory bounds. NanoTrack's largest
// net (v3's search backbone) needs 61 M (XnnpackVersusOpenCv prints each
// net's summary()); 1 G is 17 times that.
constexpr uint64_t kMaxWork = uint64_t(1) << 30;

// The element count, or kMaxValueElements + 1 when it is larger (no overflow).
size_t bounded_elements(const Dims& d) {
  size_t n = 1;
  for (size_t x : d) {
    if (x != 0 && n > kMaxValueElements / x)
      return kMaxValueElements + 1;
    n *= x;
  }
  return n;
}

xnn_status initialise() {
  static const xnn_status status = xnn_initialize(nullptr); // thread-safe once
  return status;
}

std::string where(const onnx::Node& n) {
  return "node '" + n.name + "' (" + n.op_type + ")";
}

[[noreturn]] void refuse(const onnx::Node& n, const std::string& why) {
  throw XnnpackError("XNNPACK: " + where(n) + ": " + why);
}

void check(xnn_status s, const onnx::Node* n, const char* what) {
  if (s != xnn_status_success)
    throw XnnpackError(std::string("XNNPACK: ") + (n ? where(*n) + ": " : "") + what +
                       " failed (status " + std::to_string(int(s)) + ")");
}

std::string dims_text(const Dims& d) {
  std::string s = "[";
  for (size_t i = 0; i < d.size(); ++i) {
    if (i > 0)
      s += ',';
    s += std::to_string(d[i]);
  }
  return s + "]";
}

// What XNNPACK sees: 4-D tensors channels-last.
Dims physical(const Dims& d) {
  return d.size() == 4 ? Dims{d[0], d[2], d[3], d[1]} : d;
}

// A 4-D tensor whose NCHW and NHWC orders are the same bytes.
bool same_in_both_layouts(const Dims& d) {
  return d.size() != 4 || d[1] == 1 || d[2] * d[3] == 1;
}

// The 8-bit parameters of a constant operand: its own range.
int8::Quantisation constant_quantisation(const std::vector<float>& d) {
  if (d.empty())
    return int8::quantise_range({0, 0});
  return int8::quantise_range(
      {*std::min_element(d.begin(), d.end()), *std::max_element(d.begin(), d.end())});
}

// Hard sigmoid's product alpha x in 8 bits: the input's range times alpha.
int8::Quantisation hard_sigmoid_product(int8::Quantisation in, float alpha) {
  const float lo = float(-128 - in.zero_point) * in.scale * alpha,
              hi = float(127 - in.zero_point) * in.scale * alpha;
  return int8::quantise_range({std::min(lo, hi), std::max(lo, hi)});
}

// A rescaling factor XNNPACK's 8-bit operators accept: the bounds its
// operators check, narrowed by a factor of two (it asserts on some rather
// than refusing them, which would end the process).
bool rescale_fits(double r, double lo, double hi) {
  return std::isfinite(r) && r >= 2 * lo && r < hi / 2;
}

enum class Kind { Xnn, Host, Alias, Dead };

struct Planned {
  const onnx::Node* node = nullptr;
  Kind kind = Kind::Host;
  std::vector<std::string> inputs; // resolved through aliases; "" for omitted
  Dims out;
  // Per-op details worked out while planning.
  host::ConvShape conv;
  size_t pad_bottom = 0, pad_right = 0;
  float lo = -kInf, hi = kInf; // Clip / Relu bounds
  std::vector<size_t> perm;
  std::vector<host::SliceAxis> slice;
  size_t axis = 0;
  size_t kernel_h = 0, kernel_w = 0; // MaxPool's window
  size_t scale = 1;                  // Resize's integer factor
  bool int8 = false;                 // lowered in signed 8 bits
};

struct Value {
  Dims dims;
  const onnx::Tensor* constant = nullptr;
  int plain = -1, nhwc = -1; // buffer indices; rank != 4 uses plain only
};

using Values = std::map<std::string, Value, std::less<>>;

} // namespace

struct XnnpackProgram::Impl {
  std::vector<std::vector<float>> buffers;
  std::deque<std::vector<float>> statics; // XNNPACK reads these for the runtimes' life
  std::deque<std::vector<int8_t>> statics8;
  std::deque<std::vector<int32_t>> statics32;
  bool expose = false;
  std::optional<int8::Ranges> ranges;
  std::map<std::string, int8::Quantisation, std::less<>> quant; // of values computed in 8 bits
  int int8_node_count = 0;
  Values values;
  std::map<std::string, std::string, std::less<>> aliases;
  std::vector<std::function<void()>> steps;
  std::vector<xnn_runtime_t> runtimes;
  std::vector<std::string> inputs, outputs; // resolved names
  std::map<std::string, std::string, std::less<>> output_alias;
  int xnn_node_count = 0, host_step_count = 0;
  uint64_t work = 0; // multiply-adds a run asks for (kMaxWork)

  ~Impl() {
    for (xnn_runtime_t r : runtimes)
      xnn_delete_runtime(r);
  }

  std::string resolve(const std::string& name) const {
    const auto it = aliases.find(name);
    return it == aliases.end() ? name : it->second;
  }

  size_t total_elements = 0;

  int new_buffer(size_t elements) {
    total_elements += elements + kPadFloats;
    if (elements > kMaxValueElements || total_elements > kMaxTotalElements)
      throw XnnpackError("XNNPACK: the model needs more than " +
                         std::to_string(kMaxTotalElements * 4 >> 20) + " MiB of tensors");
    buffers.emplace_back(elements + kPadFloats, 0.0f);
    return int(buffers.size() - 1);
  }
  float* data(int buffer) { return buffers[size_t(buffer)].data(); }

  // The value in the layout asked for (rank 4: NHWC or plain NCHW), adding a
  // conversion step the first time it is needed in the layout it lacks.
  float* get(const std::string& name, bool nhwc) {
    Value& v = values.at(name);
    const size_t n = host::elements(v.dims);
    if (v.plain < 0 && v.nhwc < 0) { // a constant used as a runtime tensor
      if (!v.constant || !v.constant->is_float)
        throw XnnpackError("XNNPACK: value '" + name + "' is used before it is computed");
      v.plain = new_buffer(n);
      std::copy(v.constant->floats.begin(), v.constant->floats.end(), data(v.plain));
      if (v.dims.size() == 4) {
        v.nhwc = new_buffer(n);
        host::nchw_to_nhwc(data(v.plain), v.dims, data(v.nhwc));
      }
    }
    if (v.dims.size() != 4)
      return data(v.plain);
    int& want = nhwc ? v.nhwc : v.plain;
    if (want < 0) {
      want = new_buffer(n);
      const float* src = data(nhwc ? v.plain : v.nhwc);
      float* dst = data(want);
      const Dims dims = v.dims;
      if (nhwc)
        steps.push_back([src, dst, dims] { host::nchw_to_nhwc(src, dims, dst); });
      else
        steps.push_back([src, dst, dims] { host::nhwc_to_nchw(src, dims, dst); });
      ++host_step_count;
    }
    return data(want);
  }

  const float* static_data(std::vector<float> d) {
    d.resize(d.size() + kPadFloats, 0.0f);
    statics.push_back(std::move(d));
    return statics.back().data();
  }
  template <typename T> const T* static_data(std::deque<std::vector<T>>& store, std::vector<T> d) {
    d.resize(d.size() + XNN_EXTRA_BYTES / sizeof(T) + 1, T(0));
    store.push_back(std::move(d));
    return store.back().data();
  }

  // The 8-bit parameters of a value: those it was computed with, else
  // those of its calibrated range; none without a range.
  std::optional<int8::Quantisation> value_quant(const std::string& name) const {
    const auto q = quant.find(name);
    if (q != quant.end())
      return q->second;
    if (!ranges)
      return std::nullopt;
    const auto r = ranges->find(name);
    if (r == ranges->end())
      return std::nullopt;
    return int8::quantise_range(r->second);
  }
  void choose_int8(std::vector<Planned>& planned,
                   const std::map<std::string, std::set<size_t>>& consumers,
                   const std::set<std::string>& graph_outputs);
  bool int8_eligible(const Planned& p) const;
  bool int8_scales_fit(const Planned& p, int8::Quantisation out) const;

  class Subgraph;
  Planned plan_node(const onnx::Node& node);
  void plan(const onnx::Graph& g, std::vector<Planned>& planned);
  void emit_host(Planned& p);
  void emit_channels_last_copy(const Planned& p);
  void emit_xnn(const std::vector<Planned>& planned, size_t from, size_t to,
                const std::map<std::string, std::set<size_t>>& consumers,
                const std::set<std::string>& graph_outputs);
};

namespace {

Dims to_dims(const std::vector<int64_t>& d, const std::string& what) {
  Dims out;
  for (int64_t x : d) {
    if (x <= 0)
      throw XnnpackError("XNNPACK: " + what + " has no fixed positive size");
    out.push_back(size_t(x));
  }
  return out;
}

Dims broadcast(const onnx::Node& n, Dims a, Dims b) {
  const size_t rank = std::max(a.size(), b.size());
  a.insert(a.begin(), rank - a.size(), 1);
  b.insert(b.begin(), rank - b.size(), 1);
  Dims out(rank);
  for (size_t i = 0; i < rank; ++i) {
    if (a[i] != b[i] && a[i] != 1 && b[i] != 1)
      refuse(n, "shapes " + dims_text(a) + " and " + dims_text(b) + " do not broadcast");
    out[i] = std::max(a[i], b[i]);
  }
  return out;
}

// A constant's data for XNNPACK: padded with leading ones to `rank`, then
// channels-last when 4-D.
std::vector<float> static_layout(const onnx::Tensor& t, size_t rank, Dims& phys) {
  Dims d = to_dims(t.dims, "a constant");
  d.insert(d.begin(), rank - d.size(), 1);
  phys = physical(d);
  if (d.size() != 4)
    return t.floats;
  std::vector<float> out(t.floats.size());
  host::nchw_to_nhwc(t.floats.data(), d, out.data());
  return out;
}

} // namespace

namespace {

// One node's plan: its inputs looked up and held to what its operator
// accepts, its output's size and whether XNNPACK, the host or neither runs
// it. Every refusal names the node.
class NodePlanner {
public:
  NodePlanner(const onnx::Node& node, Planned& p, const Values& values)
      : node_(node), p_(p), values_(values) {}

  void plan_conv();
  void plan_activation();
  void plan_clip();
  void plan_exp() { p_.out = x(), p_.kind = Kind::Host; }
  void plan_elementwise();
  void plan_global_average_pool();
  void plan_gemm();
  void plan_reshape();
  void plan_transpose();
  void plan_matmul();
  void plan_slice();
  void plan_concat();
  void plan_max_pool();
  void plan_resize();

  // Multiply-adds per output value: the inner dimension of a product, the
  // kernel of a convolution, the pooled plane; one for the rest. Every
  // factor is bounded by kMaxValueElements, so the caller's sum cannot
  // overflow before it is checked.
  uint64_t work_per_output() const;

  bool has(size_t i) const { return i < p_.inputs.size() && !p_.inputs[i].empty(); }
  const Value& value(size_t i) const;
  const Dims& x() const { return value(0).dims; }

private:
  const onnx::Tensor& constant(size_t i) const;
  const onnx::Tensor& float_constant(size_t i) const;
  // An optional input that, when it is a constant, must hold floats.
  void floats_if_constant(size_t i) const;
  float scalar(size_t i) const;
  std::vector<int64_t> integers(size_t i) const;
  host::SliceAxis slice_axis(int64_t start, int64_t end, int64_t step, size_t dim) const;
  size_t reshape_entry(const std::vector<int64_t>& shape, size_t i, bool allow_zero) const;
  std::string attr_s(const char* name, const char* fallback) const {
    return node_.has(name) ? node_.attributes.at(name).s : std::string(fallback);
  }
  void refuse_auto_pad() const;
  size_t resize_factor() const;

  const onnx::Node& node_;
  Planned& p_;
  const Values& values_;
};

const Value& NodePlanner::value(size_t i) const {
  if (!has(i))
    refuse(node_, "input " + std::to_string(i) + " is missing");
  const auto it = values_.find(p_.inputs[i]);
  if (it == values_.end())
    refuse(node_, "input '" + p_.inputs[i] + "' is not defined before it is used");
  return it->second;
}

const onnx::Tensor& NodePlanner::constant(size_t i) const {
  const Value& v = value(i);
  if (!v.constant)
    refuse(node_, "input '" + p_.inputs[i] + "' must be a constant");
  return *v.constant;
}

const onnx::Tensor& NodePlanner::float_constant(size_t i) const {
  const onnx::Tensor& t = constant(i);
  if (!t.is_float)
    refuse(node_, "input '" + p_.inputs[i] + "' must hold floats");
  return t;
}

void NodePlanner::floats_if_constant(size_t i) const {
  if (has(i) && value(i).constant)
    float_constant(i);
}

float NodePlanner::scalar(size_t i) const {
  const onnx::Tensor& t = constant(i);
  if (t.elements() != 1 || !t.is_float)
    refuse(node_, "input '" + p_.inputs[i] + "' must be a float scalar");
  return t.floats[0];
}

std::vector<int64_t> NodePlanner::integers(size_t i) const {
  const onnx::Tensor& t = constant(i);
  if (t.is_float)
    refuse(node_, "input " + std::to_string(i) + " must hold integers");
  return t.ints;
}

void NodePlanner::refuse_auto_pad() const {
  const std::string auto_pad = attr_s("auto_pad", "NOTSET");
  if (auto_pad != "NOTSET")
    refuse(node_, "auto_pad " + auto_pad + " is not supported");
}

void NodePlanner::plan_conv() {
  const Dims w = value(1).dims;
  floats_if_constant(1);
  floats_if_constant(2);
  const int64_t group = node_.attr_i("group", 1);
  if (group < 1 || group > 65536)
    refuse(node_, "group out of range");
  refuse_auto_pad();
  const auto pads = node_.attr_ints("pads", {0, 0, 0, 0});
  const auto strides = node_.attr_ints("strides", {1, 1});
  const auto dilations = node_.attr_ints("dilations", {1, 1});
  if (x().size() != 4 || w.size() != 4 || pads.size() != 4 || strides.size() != 2 ||
      dilations.size() != 2)
    refuse(node_, "only 2-D convolutions are supported");
  for (int64_t v : pads)
    if (v < 0 || v > 1024)
      refuse(node_, "padding out of range");
  for (int64_t v : {strides[0], strides[1], dilations[0], dilations[1]})
    if (v < 1 || v > 1024)
      refuse(node_, "stride or dilation out of range");
  p_.conv = {size_t(pads[0]),      size_t(pads[1]),      size_t(strides[0]), size_t(strides[1]),
             size_t(dilations[0]), size_t(dilations[1]), size_t(group)};
  p_.pad_bottom = size_t(pads[2]), p_.pad_right = size_t(pads[3]);
  try {
    p_.out = host::conv_dims(x(), w, p_.conv, p_.pad_bottom, p_.pad_right);
  } catch (const std::invalid_argument& e) {
    refuse(node_, e.what());
  }
  if (has(2) && host::elements(value(2).dims) != w[0])
    refuse(node_, "bias size does not match the output channels");
  p_.kind = value(1).constant && (!has(2) || value(2).constant) ? Kind::Xnn : Kind::Host;
}

void NodePlanner::plan_activation() {
  p_.out = x(), p_.kind = Kind::Xnn;
  if (node_.op_type == "Relu")
    p_.lo = 0;
}

void NodePlanner::plan_clip() {
  p_.out = x(), p_.kind = Kind::Xnn;
  p_.lo = has(1) ? scalar(1) : node_.attr_f("min", -kInf);
  p_.hi = has(2) ? scalar(2) : node_.attr_f("max", kInf);
  if (!(p_.lo <= p_.hi))
    refuse(node_, "min above max");
}

void NodePlanner::plan_elementwise() {
  const Value &a = value(0), &b = value(1);
  floats_if_constant(0);
  floats_if_constant(1);
  p_.out = broadcast(node_, a.dims, b.dims);
  if (a.constant && b.constant)
    refuse(node_, "both operands are constants (fold them before converting)");
  if ((!a.constant && a.dims.size() != p_.out.size()) ||
      (!b.constant && b.dims.size() != p_.out.size()))
    refuse(node_, "a computed operand of lower rank than the result");
  p_.kind = Kind::Xnn;
}

void NodePlanner::plan_global_average_pool() {
  if (x().size() != 4)
    refuse(node_, "input is not 4-D");
  p_.out = {x()[0], x()[1], 1, 1}, p_.kind = Kind::Xnn;
}

void NodePlanner::plan_gemm() {
  const onnx::Tensor& b = float_constant(1);
  floats_if_constant(2);
  if (has(2) && !value(2).constant)
    refuse(node_, "a computed bias is not supported");
  if (node_.attr_i("transA", 0) != 0)
    refuse(node_, "transA is not supported");
  if (x().size() != 2 || b.dims.size() != 2)
    refuse(node_, "operands must be 2-D");
  const bool trans_b = node_.attr_i("transB", 0) != 0;
  const size_t k = size_t(b.dims[trans_b ? 1 : 0]), n = size_t(b.dims[trans_b ? 0 : 1]);
  if (k != x()[1])
    refuse(node_, "inner dimensions differ");
  if (has(2) && size_t(constant(2).elements()) != n)
    refuse(node_, "bias must have one value per output");
  p_.out = {x()[0], n}, p_.kind = Kind::Xnn;
}

// Shape entry i as a size: 0 copies the input's dimension (unless
// allowzero), -1 is 1 here and inferred by the caller.
size_t NodePlanner::reshape_entry(const std::vector<int64_t>& shape, size_t i,
                                  bool allow_zero) const {
  int64_t d = shape[i];
  if (d == 0 && !allow_zero) {
    if (i >= x().size())
      refuse(node_, "a 0 in the shape beyond the input's rank");
    d = int64_t(x()[i]);
  }
  if (d == -1)
    return 1;
  if (d <= 0)
    refuse(node_, "shape entry " + std::to_string(d));
  return size_t(d);
}

void NodePlanner::plan_reshape() {
  if (value(0).constant)
    refuse(node_, "reshaping a constant (fold it before converting)");
  const onnx::Tensor& shape = constant(1);
  if (shape.is_float || shape.ints.empty() || shape.ints.size() > 6)
    refuse(node_, "shape must be 1 to 6 integers");
  const bool allow_zero = node_.attr_i("allowzero", 0) != 0;
  Dims out;
  int infer = -1;
  size_t known = 1;
  for (size_t i = 0; i < shape.ints.size(); ++i) {
    const size_t d = reshape_entry(shape.ints, i, allow_zero);
    if (shape.ints[i] == -1) {
      if (infer >= 0)
        refuse(node_, "more than one -1 in the shape");
      infer = int(i);
    }
    out.push_back(d);
    known *= d;
  }
  const size_t total = host::elements(x());
  if (infer >= 0) {
    if (known == 0 || total % known != 0)
      refuse(node_, "shape does not divide the input");
    out[size_t(infer)] = total / known;
  }
  if (host::elements(out) != total)
    refuse(node_, dims_text(x()) + " cannot be reshaped to " + dims_text(out));
  p_.out = out;
  p_.kind = out == x()                                               ? Kind::Alias
            : same_in_both_layouts(x()) && same_in_both_layouts(out) ? Kind::Xnn
                                                                     : Kind::Host;
}

void NodePlanner::plan_transpose() {
  std::vector<int64_t> perm = node_.attr_ints("perm", {});
  if (perm.empty())
    for (size_t i = x().size(); i-- > 0;)
      perm.push_back(int64_t(i));
  std::vector<bool> seen(x().size(), false);
  if (perm.size() != x().size())
    refuse(node_, "perm has the wrong length");
  for (int64_t a : perm) {
    if (a < 0 || size_t(a) >= x().size() || seen[size_t(a)])
      refuse(node_, "perm is not a permutation");
    seen[size_t(a)] = true;
    p_.perm.push_back(size_t(a));
    p_.out.push_back(x()[size_t(a)]);
  }
  p_.kind = Kind::Host;
}

void NodePlanner::plan_matmul() {
  try {
    p_.out = host::matmul_dims(x(), value(1).dims);
  } catch (const std::invalid_argument& e) {
    refuse(node_, e.what());
  }
  p_.kind = Kind::Host;
}

// One sliced axis of size `dim`: negative bounds count from the end and
// both are clamped to the axis, as ONNX says.
host::SliceAxis NodePlanner::slice_axis(int64_t start, int64_t end, int64_t step,
                                        size_t dim) const {
  if (step <= 0)
    refuse(node_, "only positive steps are supported");
  const auto clamp_bound = [&](int64_t v) {
    if (v < 0)
      v += int64_t(dim);
    return std::clamp<int64_t>(v, 0, int64_t(dim));
  };
  const int64_t s = clamp_bound(start), e = clamp_bound(end);
  const size_t count = e > s ? size_t((e - s + step - 1) / step) : 0;
  if (count == 0)
    refuse(node_, "empty slice");
  return {s, step, count};
}

void NodePlanner::plan_slice() {
  const auto starts = integers(1), ends = integers(2);
  std::vector<int64_t> axes;
  if (has(3))
    axes = integers(3);
  else
    for (size_t i = 0; i < starts.size(); ++i)
      axes.push_back(int64_t(i));
  const std::vector<int64_t> steps = has(4) ? integers(4) : std::vector<int64_t>(starts.size(), 1);
  if (ends.size() != starts.size() || axes.size() != starts.size() || steps.size() != starts.size())
    refuse(node_, "starts, ends, axes and steps differ in length");
  const size_t rank = x().size();
  p_.slice.resize(rank);
  for (size_t i = 0; i < rank; ++i)
    p_.slice[i] = {0, 1, x()[i]};
  for (size_t k = 0; k < starts.size(); ++k) {
    const int64_t axis = axes[k] < 0 ? axes[k] + int64_t(rank) : axes[k];
    if (axis < 0 || size_t(axis) >= rank)
      refuse(node_, "axis out of range");
    p_.slice[size_t(axis)] = slice_axis(starts[k], ends[k], steps[k], x()[size_t(axis)]);
  }
  for (const host::SliceAxis& a : p_.slice)
    p_.out.push_back(a.count);
  p_.kind = Kind::Host;
}

void NodePlanner::plan_concat() {
  const Dims& first = x();
  int64_t axis = node_.attr_i("axis", 0);
  if (axis < 0)
    axis += int64_t(first.size());
  if (axis < 0 || size_t(axis) >= first.size())
    refuse(node_, "axis out of range");
  p_.axis = size_t(axis);
  p_.out = first;
  p_.out[p_.axis] = 0;
  for (size_t i = 0; i < p_.inputs.size(); ++i) {
    const Dims d = value(i).dims;
    for (size_t k = 0; k < d.size(); ++k)
      if (d.size() != first.size() || (k != p_.axis && d[k] != first[k]))
        refuse(node_, "inputs differ outside the axis");
    p_.out[p_.axis] += d[p_.axis];
  }
  p_.kind = Kind::Host;
}

void NodePlanner::plan_max_pool() {
  refuse_auto_pad();
  if (node_.attr_i("ceil_mode", 0) != 0 || node_.attr_i("storage_order", 0) != 0)
    refuse(node_, "ceil_mode and storage_order are not supported");
  const auto kernel = node_.attr_ints("kernel_shape", {});
  const auto pads = node_.attr_ints("pads", {0, 0, 0, 0});
  const auto strides = node_.attr_ints("strides", {1, 1});
  const auto dilations = node_.attr_ints("dilations", {1, 1});
  if (x().size() != 4 || kernel.size() != 2 || pads.size() != 4 || strides.size() != 2 ||
      dilations.size() != 2)
    refuse(node_, "only 2-D pooling is supported");
  for (int64_t v : {kernel[0], kernel[1], strides[0], strides[1], dilations[0], dilations[1]})
    if (v < 1 || v > 1024)
      refuse(node_, "kernel, stride or dilation out of range");
  const bool padded = pads[0] > 0 || pads[1] > 0 || pads[2] > 0 || pads[3] > 0;
  // XNNPACK reads a window's padded positions as the nearest pixel of the
  // image, which leaves the maximum unchanged only when that pixel is in
  // the window: no dilation, and no window wholly in the padding.
  if (padded && (dilations[0] != 1 || dilations[1] != 1))
    refuse(node_, "dilation with padding is not supported");
  for (size_t i = 0; i < 4; ++i)
    if (pads[i] < 0 || pads[i] >= kernel[i % 2])
      refuse(node_, "padding must be smaller than the window");
  p_.conv = {size_t(pads[0]),
             size_t(pads[1]),
             size_t(strides[0]),
             size_t(strides[1]),
             size_t(dilations[0]),
             size_t(dilations[1]),
             1};
  p_.pad_bottom = size_t(pads[2]), p_.pad_right = size_t(pads[3]);
  p_.kernel_h = size_t(kernel[0]), p_.kernel_w = size_t(kernel[1]);
  const size_t eh = (p_.kernel_h - 1) * p_.conv.dilation_h + 1;
  const size_t ew = (p_.kernel_w - 1) * p_.conv.dilation_w + 1;
  const size_t ih = x()[2] + p_.conv.pad_top + p_.pad_bottom;
  const size_t iw = x()[3] + p_.conv.pad_left + p_.pad_right;
  if (ih < eh || iw < ew)
    refuse(node_, "the window is larger than the padded input");
  p_.out = {x()[0], x()[1], (ih - eh) / p_.conv.stride_h + 1, (iw - ew) / p_.conv.stride_w + 1};
  p_.kind = Kind::Xnn;
}

// The integer factor of a nearest-neighbour Resize that repeats each pixel
// s x s times, from its scales (or, where they are empty, its sizes).
size_t NodePlanner::resize_factor() const {
  // Resize-10 takes (X, scales); Resize-11 and later (X, roi, scales, sizes).
  const size_t scales_at = p_.inputs.size() == 2 ? 1 : 2;
  std::vector<double> scales;
  if (has(scales_at) && constant(scales_at).elements() > 0)
    for (float f : float_constant(scales_at).floats)
      scales.push_back(f);
  else if (has(3))
    for (int64_t d : integers(3))
      scales.push_back(scales.size() < x().size() ? double(d) / double(x()[scales.size()]) : 0.0);
  if (scales.size() != 4)
    refuse(node_, "needs 4 scales or 4 sizes");
  const double s = scales[2];
  if (scales[0] != 1 || scales[1] != 1 || scales[3] != s || s != std::floor(s) || s < 1 || s > 16)
    refuse(node_, "only the same integer factor (1 to 16) on height and width is supported");
  return size_t(s);
}

void NodePlanner::plan_resize() {
  if (x().size() != 4)
    refuse(node_, "only 4-D inputs are resized");
  const std::string mode = attr_s("mode", "nearest");
  const std::string transform = attr_s("coordinate_transformation_mode", "half_pixel");
  const std::string rounding = attr_s("nearest_mode", "round_prefer_floor");
  // With an integer factor s, these map output pixel k s + j (j < s) to
  // input pixel k: each input pixel repeated s x s times.
  const bool repeats = (transform == "asymmetric" && rounding == "floor") ||
                       ((transform == "half_pixel" || transform == "pytorch_half_pixel") &&
                        (rounding == "round_prefer_floor" || rounding == "round_prefer_ceil"));
  if (mode != "nearest" || !repeats)
    refuse(node_, "only nearest-neighbour upsampling by an integer factor is supported (mode " +
                      mode + ", " + transform + ", " + rounding + ")");
  p_.scale = resize_factor();
  p_.out = {x()[0], x()[1], x()[2] * p_.scale, x()[3] * p_.scale};
  p_.kind = Kind::Xnn;
}

uint64_t NodePlanner::work_per_output() const {
  const std::string& op = node_.op_type;
  if (op == "Conv")
    return uint64_t(value(1).dims[1]) * value(1).dims[2] * value(1).dims[3];
  if (op == "MatMul" || op == "Gemm")
    return x().size() >= 2 ? x().back() : 1;
  if (op == "GlobalAveragePool")
    return uint64_t(x()[2]) * x()[3];
  if (op == "MaxPool")
    return uint64_t(p_.kernel_h) * p_.kernel_w;
  return 1;
}

// What the converter reads of each operator: the most inputs it takes
// (ONNX's, for the forms read here) and how it is planned.
struct OperatorForm {
  size_t max_inputs;
  void (NodePlanner::*plan)();
};

const std::map<std::string, OperatorForm, std::less<>>& operator_forms() {
  static const std::map<std::string, OperatorForm, std::less<>> forms = {
      {"Conv", {3, &NodePlanner::plan_conv}},
      {"Relu", {1, &NodePlanner::plan_activation}},
      {"Sigmoid", {1, &NodePlanner::plan_activation}},
      {"HardSwish", {1, &NodePlanner::plan_activation}},
      {"HardSigmoid", {1, &NodePlanner::plan_activation}},
      {"Clip", {3, &NodePlanner::plan_clip}},
      {"Exp", {1, &NodePlanner::plan_exp}},
      {"Add", {2, &NodePlanner::plan_elementwise}},
      {"Mul", {2, &NodePlanner::plan_elementwise}},
      {"GlobalAveragePool", {1, &NodePlanner::plan_global_average_pool}},
      {"Gemm", {3, &NodePlanner::plan_gemm}},
      {"Reshape", {2, &NodePlanner::plan_reshape}},
      {"Transpose", {1, &NodePlanner::plan_transpose}},
      {"MatMul", {2, &NodePlanner::plan_matmul}},
      {"Slice", {5, &NodePlanner::plan_slice}},
      {"Concat", {4096, &NodePlanner::plan_concat}},
      {"MaxPool", {1, &NodePlanner::plan_max_pool}},
      {"Resize", {4, &NodePlanner::plan_resize}}};
  return forms;
}

} // namespace

Planned XnnpackProgram::Impl::plan_node(const onnx::Node& node) {
  Planned p;
  p.node = &node;
  for (const std::string& in : node.inputs)
    p.inputs.push_back(in.empty() ? in : resolve(in));
  if (node.outputs.empty())
    refuse(node, "no output");
  for (const std::string& in : p.inputs)
    if (!in.empty() && !values.count(in))
      refuse(node, "input '" + in + "' is not defined before it is used");
  const auto form = operator_forms().find(node.op_type);
  if (form != operator_forms().end() && p.inputs.size() > form->second.max_inputs)
    refuse(node, std::to_string(p.inputs.size()) + " inputs (at most " +
                     std::to_string(form->second.max_inputs) + ")");
  NodePlanner planner(node, p, values);
  if (planner.x().size() > 6)
    refuse(node, "input of rank " + std::to_string(planner.x().size()) + " (at most 6)");
  if (form == operator_forms().end())
    refuse(node, "operator not supported by the XNNPACK converter");
  (planner.*form->second.plan)();

  if (node.outputs.size() != 1)
    refuse(node, "more than one output");
  if (p.out.empty() || p.out.size() > 6 || bounded_elements(p.out) > kMaxValueElements ||
      bounded_elements(p.out) == 0)
    refuse(node, "output " + dims_text(p.out) + " is empty or too large");
  work += planner.work_per_output() * bounded_elements(p.out);
  if (work > kMaxWork)
    refuse(node, "the model asks for more than " + std::to_string(kMaxWork >> 30) +
                     " G multiply-adds a run");
  return p;
}

void XnnpackProgram::Impl::plan(const onnx::Graph& g, std::vector<Planned>& planned) {
  for (const onnx::Node& node : g.nodes) {
    Planned p = plan_node(node);
    if (p.kind == Kind::Alias) {
      aliases[node.outputs[0]] = p.inputs[0];
    } else {
      if (values.count(node.outputs[0]))
        refuse(node, "output '" + node.outputs[0] + "' is defined twice");
      values[node.outputs[0]].dims = p.out;
    }
    planned.push_back(std::move(p));
  }
}

// Slice and Concat only move values, so a rank-4 one whose input XNNPACK
// computed runs channels-last, on the tensors' NHWC dimensions: no layout
// change before it nor after it when XNNPACK reads its result.
void XnnpackProgram::Impl::emit_channels_last_copy(const Planned& p) {
  static constexpr size_t kNhwcAxis[4] = {0, 3, 1, 2}; // where each NCHW axis is in NHWC
  Value& out = values.at(p.node->outputs[0]);
  out.nhwc = new_buffer(host::elements(out.dims));
  float* dst = data(out.nhwc);
  if (p.node->op_type == "Slice") {
    const float* src = get(p.inputs[0], true);
    const Dims in = physical(values.at(p.inputs[0]).dims);
    std::vector<host::SliceAxis> axes(4);
    for (size_t a = 0; a < 4; ++a)
      axes[kNhwcAxis[a]] = p.slice[a];
    steps.push_back([=] { host::slice(src, in, axes, dst); });
  } else {
    std::vector<const float*> ins;
    std::vector<Dims> dims;
    for (const std::string& name : p.inputs) {
      ins.push_back(get(name, true));
      dims.push_back(physical(values.at(name).dims));
    }
    const size_t axis = kNhwcAxis[p.axis];
    steps.push_back([=] { host::concat(ins, dims, axis, dst); });
  }
  ++host_step_count;
}

void XnnpackProgram::Impl::emit_host(Planned& p) {
  const onnx::Node& node = *p.node;
  const std::string& op = node.op_type;
  Value& out = values.at(node.outputs[0]);
  const size_t n = host::elements(out.dims);
  if (op == "Reshape") { // same bytes, new meaning: share the plain buffer
    get(p.inputs[0], false);
    out.plain = values.at(p.inputs[0]).plain;
    return;
  }
  if (op == "Exp") { // elementwise: keeps whichever layout it gets
    Value& in = values.at(p.inputs[0]);
    const bool nhwc = in.dims.size() == 4 && in.nhwc >= 0;
    const float* src = get(p.inputs[0], nhwc);
    (nhwc ? out.nhwc : out.plain) = new_buffer(n);
    float* dst = data(nhwc ? out.nhwc : out.plain);
    steps.push_back([src, dst, n] { host::exp(src, n, dst); });
    ++host_step_count;
    return;
  }
  if ((op == "Slice" || op == "Concat") && out.dims.size() == 4 &&
      values.at(p.inputs[0]).nhwc >= 0) {
    emit_channels_last_copy(p);
    return;
  }
  out.plain = new_buffer(n);
  float* dst = data(out.plain);
  const Dims od = out.dims;
  std::vector<const float*> ins;
  std::vector<Dims> dims;
  // Slice's other inputs are its constant bounds, already in p.slice.
  const size_t tensors = op == "Slice" ? 1 : p.inputs.size();
  for (size_t k = 0; k < tensors; ++k) {
    const std::string& name = p.inputs[k];
    ins.push_back(name.empty() ? nullptr : get(name, false));
    dims.push_back(name.empty() ? Dims{} : values.at(name).dims);
  }
  if (op == "Conv") {
    const float* bias = ins.size() > 2 ? ins[2] : nullptr;
    const host::ConvShape s = p.conv;
    steps.push_back([=] { host::conv2d(ins[0], dims[0], ins[1], dims[1], bias, s, dst, od); });
  } else if (op == "Transpose") {
    const auto perm = p.perm;
    steps.push_back([=] { host::transpose(ins[0], dims[0], perm, dst); });
  } else if (op == "MatMul") {
    steps.push_back([=] { host::matmul(ins[0], dims[0], ins[1], dims[1], dst); });
  } else if (op == "Slice") {
    const auto axes = p.slice;
    steps.push_back([=] { host::slice(ins[0], dims[0], axes, dst); });
  } else if (op == "Concat") {
    const size_t axis = p.axis;
    steps.push_back([=] { host::concat(ins, dims, axis, dst); });
  } else {
    refuse(node, "no host implementation");
  }
  ++host_step_count;
}

namespace {

// How many of an op's inputs XNNPACK takes as tensors (the rest are
// attributes held in constants: Reshape's shape, Clip's bounds).
size_t xnn_tensor_inputs(const Planned& p) {
  const std::string& op = p.node->op_type;
  return op == "Add" || op == "Mul" ? 2 : 1;
}

// The values the XNNPACK nodes of planned[from, to) compute.
std::set<std::string> produced_in(const std::vector<Planned>& planned, size_t from, size_t to) {
  std::set<std::string> produced;
  for (size_t i = from; i < to; ++i)
    if (planned[i].kind == Kind::Xnn)
      produced.insert(planned[i].node->outputs[0]);
  return produced;
}

// The computed values those nodes read from outside the run, in first-use
// order (constants become static tensors instead).
std::vector<std::string> read_from_outside(const std::vector<Planned>& planned, size_t from,
                                           size_t to, const std::set<std::string>& produced,
                                           const Values& values) {
  std::vector<std::string> names;
  for (size_t i = from; i < to; ++i)
    for (size_t k = 0; planned[i].kind == Kind::Xnn && k < xnn_tensor_inputs(planned[i]); ++k) {
      const std::string& name = planned[i].inputs[k];
      if (!produced.count(name) && !values.at(name).constant &&
          std::find(names.begin(), names.end(), name) == names.end())
        names.push_back(name);
    }
  return names;
}

// The values those nodes compute that a node outside the run reads, or
// that the graph returns.
std::vector<std::string> read_outside(const std::vector<Planned>& planned, size_t from, size_t to,
                                      const std::map<std::string, std::set<size_t>>& consumers,
                                      const std::set<std::string>& graph_outputs) {
  std::vector<std::string> names;
  for (size_t i = from; i < to; ++i) {
    if (planned[i].kind != Kind::Xnn)
      continue;
    const std::string& name = planned[i].node->outputs[0];
    bool outside = graph_outputs.count(name) > 0;
    const auto c = consumers.find(name);
    if (c != consumers.end())
      for (size_t user : c->second)
        outside = outside || user < from || user >= to;
    if (outside)
      names.push_back(name);
  }
  return names;
}

// Ops whose 8-bit result has their input's parameters (XNNPACK requires
// it: they only move or clamp values).
bool passes_quantisation_through(const std::string& op) {
  return op == "Relu" || op == "Clip" || op == "MaxPool" || op == "Reshape";
}

bool computes_in_int8(const std::string& op) {
  return op == "Conv" || op == "Gemm" || op == "Add" || op == "Mul" || op == "GlobalAveragePool" ||
         op == "HardSigmoid" || op == "Sigmoid";
}

} // namespace

bool XnnpackProgram::Impl::int8_eligible(const Planned& p) const {
  if (p.kind != Kind::Xnn)
    return false;
  const std::string& op = p.node->op_type;
  // Where its input is fp32 a pass-through op stays fp32: converting first
  // would cost more than it saves.
  if (passes_quantisation_through(op))
    return quant.count(p.inputs[0]) > 0;
  if (!computes_in_int8(op))
    return false;
  for (size_t k = 0; k < xnn_tensor_inputs(p); ++k)
    if (!values.at(p.inputs[k]).constant && !value_quant(p.inputs[k]))
      return false;
  return op == "Sigmoid" || ranges->count(p.node->outputs[0]) > 0;
}

void XnnpackProgram::Impl::choose_int8(std::vector<Planned>& planned,
                                       const std::map<std::string, std::set<size_t>>& consumers,
                                       const std::set<std::string>& graph_outputs) {
  if (!ranges)
    return;
  for (Planned& p : planned) {
    if (!int8_eligible(p))
      continue;
    p.int8 = true;
    const std::string& op = p.node->op_type;
    const std::string& out = p.node->outputs[0];
    if (passes_quantisation_through(op)) {
      quant[out] = quant.at(p.inputs[0]);
      continue;
    }
    if (op == "Sigmoid") { // XNNPACK's 8-bit sigmoid writes exactly these
      quant[out] = {1.0f / 256.0f, -128};
      continue;
    }
    int8::Range r = ranges->at(out);
    // Read only by a ReLU or Clip: quantise to what survives the clamp, so
    // that all 256 levels hold values that matter and the clamp, which
    // keeps its input's parameters, is exact (XNNPACK then fuses it).
    const auto c = consumers.find(out);
    if (c != consumers.end() && c->second.size() == 1 && !graph_outputs.count(out)) {
      const Planned& next = planned[*c->second.begin()];
      const std::string& next_op = next.node->op_type;
      const auto next_range = ranges->find(next.node->outputs[0]);
      if ((next_op == "Relu" || next_op == "Clip") && next.kind == Kind::Xnn &&
          next_range != ranges->end())
        r = next_range->second;
    }
    quant[out] = int8::quantise_range(r);
    if (!int8_scales_fit(p, quant[out])) {
      p.int8 = false;
      quant.erase(out);
    }
  }
}

// One run of XNNPACK nodes as one XNNPACK subgraph: its external values
// bound to the program's buffers, its nodes lowered in order, and the
// runtime that runs it appended to the program's steps.
class XnnpackProgram::Impl::Subgraph {
public:
  Subgraph(Impl& m, size_t external_values) : m_(m), subgraph_(nullptr, xnn_delete_subgraph) {
    xnn_subgraph_t sg = nullptr;
    check(xnn_create_subgraph(uint32_t(external_values), 0, &sg), nullptr, "create subgraph");
    subgraph_.reset(sg);
  }

  void add_input(const std::string& name) {
    const uint32_t external = uint32_t(externals_.size());
    float* buffer = m_.get(name, true);
    ids_[name] = define(m_.values.at(name).dims, external, XNN_VALUE_FLAG_EXTERNAL_INPUT, nullptr);
    externals_.push_back({external, buffer});
  }

  void add_output(const std::string& name) {
    const uint32_t external = uint32_t(externals_.size());
    Value& v = m_.values.at(name);
    const int buffer = m_.new_buffer(host::elements(v.dims));
    (v.dims.size() == 4 ? v.nhwc : v.plain) = buffer;
    ids_[name] = define(v.dims, external, XNN_VALUE_FLAG_EXTERNAL_OUTPUT, nullptr);
    externals_.push_back({external, m_.data(buffer)});
  }

  void lower(const Planned& p);

  // The runtime, set up on the bound buffers; the program owns it.
  void finish() {
    xnn_runtime_t runtime = nullptr;
    check(xnn_create_runtime_v2(subgraph_.get(), nullptr, 0, &runtime), nullptr, "create runtime");
    m_.runtimes.push_back(runtime);
    check(xnn_setup_runtime(runtime, externals_.size(), externals_.data()), nullptr,
          "set up runtime");
    m_.steps.push_back([runtime] {
      if (xnn_invoke_runtime(runtime) != xnn_status_success)
        throw XnnpackError("XNNPACK: a runtime failed to run");
    });
  }

private:
  uint32_t define(const Dims& logical, uint32_t external, uint32_t flags, const onnx::Node* n) {
    const Dims phys = physical(logical);
    uint32_t id = 0;
    check(xnn_define_tensor_value(subgraph_.get(), xnn_datatype_fp32, phys.size(), phys.data(),
                                  nullptr, external, flags, &id),
          n, "define tensor");
    return id;
  }

  uint32_t define_int8(const Dims& logical, int8::Quantisation q, const onnx::Node& n) {
    const Dims phys = physical(logical);
    uint32_t id = 0;
    check(xnn_define_quantized_tensor_value(subgraph_.get(), xnn_datatype_qint8, q.zero_point,
                                            q.scale, phys.size(), phys.data(), nullptr,
                                            XNN_INVALID_VALUE_ID, 0, &id),
          &n, "define 8-bit tensor");
    return id;
  }

  // A value as fp32, converted from its 8-bit form the first time an fp32
  // node reads it.
  uint32_t id_of(const std::string& name, const onnx::Node& n) {
    const auto it = ids_.find(name);
    if (it != ids_.end())
      return it->second;
    const auto q = qids_.find(name);
    if (q == qids_.end())
      refuse(n, "input '" + name + "' is not available to XNNPACK");
    const uint32_t id = define(m_.values.at(name).dims, XNN_INVALID_VALUE_ID, 0, &n);
    check(xnn_define_convert(subgraph_.get(), q->second, id, 0), &n, "convert to fp32");
    return ids_[name] = id;
  }

  // A value in 8 bits, converted from fp32 (with its calibrated range) the
  // first time an 8-bit node reads it.
  uint32_t int8_id_of(const std::string& name, const onnx::Node& n) {
    const auto q = qids_.find(name);
    if (q != qids_.end())
      return q->second;
    const auto it = ids_.find(name);
    const auto quant = m_.value_quant(name);
    if (it == ids_.end() || !quant)
      refuse(n, "input '" + name + "' is not available to XNNPACK in 8 bits");
    const uint32_t id = define_int8(m_.values.at(name).dims, *quant, n);
    check(xnn_define_convert(subgraph_.get(), it->second, id, 0), &n, "convert to 8 bits");
    return qids_[name] = id;
  }

  // A static tensor of these dims (already in XNNPACK's order).
  uint32_t constant_id(std::vector<float> d, const Dims& phys, const onnx::Node& n) {
    uint32_t id = 0;
    check(xnn_define_tensor_value(subgraph_.get(), xnn_datatype_fp32, phys.size(), phys.data(),
                                  m_.static_data(std::move(d)), XNN_INVALID_VALUE_ID, 0, &id),
          &n, "define constant");
    return id;
  }

  // Input k of an elementwise op: a computed tensor, or a constant laid
  // out for the result's rank.
  uint32_t operand(const Planned& p, size_t k) {
    const Value& v = m_.values.at(p.inputs[k]);
    if (!v.constant)
      return id_of(p.inputs[k], *p.node);
    Dims phys;
    std::vector<float> d = static_layout(*v.constant, p.out.size(), phys);
    return constant_id(std::move(d), phys, *p.node);
  }

  // A static 8-bit tensor holding these values, on their own range.
  uint32_t int8_constant_id(const std::vector<float>& d, const Dims& phys, const onnx::Node& n) {
    const int8::Quantisation q = constant_quantisation(d);
    std::vector<int8_t> values(d.size());
    for (size_t i = 0; i < d.size(); ++i)
      values[i] = int8_t(std::clamp(std::lround(d[i] / q.scale) + q.zero_point, -128L, 127L));
    uint32_t id = 0;
    check(xnn_define_quantized_tensor_value(
              subgraph_.get(), xnn_datatype_qint8, q.zero_point, q.scale, phys.size(), phys.data(),
              m_.static_data(m_.statics8, std::move(values)), XNN_INVALID_VALUE_ID, 0, &id),
          &n, "define 8-bit constant");
    return id;
  }

  uint32_t int8_operand(const Planned& p, size_t k) {
    const Value& v = m_.values.at(p.inputs[k]);
    if (!v.constant)
      return int8_id_of(p.inputs[k], *p.node);
    Dims phys;
    const std::vector<float> d = static_layout(*v.constant, p.out.size(), phys);
    return int8_constant_id(d, phys, *p.node);
  }

  // Per-channel weights (channel = dimension 0 of `phys`) and their bias,
  // as XNNPACK's qcint8 / qcint32 static tensors.
  std::pair<uint32_t, uint32_t> int8_weights(const std::vector<float>& filter, const Dims& phys,
                                             const std::vector<float>& bias, float input_scale,
                                             const onnx::Node& n);

  void lower_int8(const Planned& p);
  void lower_hard_sigmoid_int8(const Planned& p, uint32_t y);

  void lower_conv(const Planned& p, uint32_t y);
  void lower_hard_sigmoid(const Planned& p, uint32_t y);
  void lower_gemm(const Planned& p, uint32_t y);
  void lower_max_pool(const Planned& p, uint32_t y);
  void lower_resize(const Planned& p, uint32_t y);

  Impl& m_;
  std::unique_ptr<xnn_subgraph, decltype(&xnn_delete_subgraph)> subgraph_;
  std::map<std::string, uint32_t> ids_;  // fp32 values
  std::map<std::string, uint32_t> qids_; // their 8-bit forms
  std::vector<xnn_external_value> externals_;
};

namespace {

// A Conv's weights as XNNPACK wants them (OIHW -> OHWI), its physical
// dims, and its bias (zeros when it has none).
struct ConvWeights {
  std::vector<float> filter, bias;
  Dims phys; // O, KH, KW, CG
};

ConvWeights conv_weights(const Planned& p, const Values& values) {
  const onnx::Tensor& w = *values.at(p.inputs[1]).constant;
  const size_t O = size_t(w.dims[0]), CG = size_t(w.dims[1]), KH = size_t(w.dims[2]),
               KW = size_t(w.dims[3]);
  ConvWeights cw;
  cw.filter.resize(w.floats.size());
  for (size_t o = 0; o < O; ++o)
    for (size_t c = 0; c < CG; ++c)
      for (size_t k = 0; k < KH * KW; ++k)
        cw.filter[(o * KH * KW + k) * CG + c] = w.floats[(o * CG + c) * KH * KW + k];
  cw.bias.assign(O, 0.0f);
  if (p.inputs.size() > 2 && !p.inputs[2].empty())
    cw.bias = values.at(p.inputs[2]).constant->floats;
  cw.phys = {O, KH, KW, CG};
  return cw;
}

// Gemm's filter [N, K] (B or Bᵀ scaled by alpha) and bias (C scaled by beta).
ConvWeights gemm_weights(const Planned& p, const Values& values) {
  const onnx::Node& n = *p.node;
  const onnx::Tensor& b = *values.at(p.inputs[1]).constant;
  const bool trans_b = n.attr_i("transB", 0) != 0;
  const size_t N = p.out[1], K = values.at(p.inputs[0]).dims[1];
  const float alpha = n.attr_f("alpha", 1.0f), beta = n.attr_f("beta", 1.0f);
  ConvWeights gw;
  gw.filter.resize(N * K);
  for (size_t o = 0; o < N; ++o)
    for (size_t k = 0; k < K; ++k)
      gw.filter[o * K + k] = alpha * b.floats[trans_b ? o * K + k : k * N + o];
  gw.bias.assign(N, 0.0f);
  if (p.inputs.size() > 2 && !p.inputs[2].empty()) {
    const auto& c = values.at(p.inputs[2]).constant->floats;
    for (size_t o = 0; o < N; ++o)
      gw.bias[o] = beta * c[o];
  }
  gw.phys = {N, K};
  return gw;
}

void define_convolution(xnn_subgraph_t sg, const Planned& p, const Dims& w, uint32_t x,
                        uint32_t wid, uint32_t bid, uint32_t y) {
  const host::ConvShape& s = p.conv;
  const size_t O = w[0], KH = w[1], KW = w[2], CG = w[3];
  check(xnn_define_convolution_2d(
            sg, uint32_t(s.pad_top), uint32_t(p.pad_right), uint32_t(p.pad_bottom),
            uint32_t(s.pad_left), uint32_t(KH), uint32_t(KW), uint32_t(s.stride_h),
            uint32_t(s.stride_w), uint32_t(s.dilation_h), uint32_t(s.dilation_w),
            uint32_t(s.groups), CG, O / s.groups, -kInf, kInf, x, wid, bid, y, 0),
        p.node, "convolution");
}

} // namespace

// XNNPACK's bounds on its 8-bit operators' rescaling factors (input scale
// times weight scale over output scale, and the like): a node outside them
// stays fp32.
bool XnnpackProgram::Impl::int8_scales_fit(const Planned& p, int8::Quantisation out) const {
  const std::string& op = p.node->op_type;
  const auto in = [&](size_t k) {
    const Value& v = values.at(p.inputs[k]);
    return v.constant ? constant_quantisation(v.constant->floats) : *value_quant(p.inputs[k]);
  };
  if (op == "Conv" || op == "Gemm") {
    const ConvWeights w = op == "Conv" ? conv_weights(p, values) : gemm_weights(p, values);
    const int8::ChannelWeights q =
        int8::quantise_per_channel(w.filter, op == "Conv" ? w.phys[0] : 1);
    for (float scale : q.scales)
      if (!rescale_fits(double(in(0).scale) * scale / out.scale, 0x1p-32, 0x1p8))
        return false;
    return true;
  }
  if (op == "Add")
    return rescale_fits(double(in(0).scale) / out.scale, 0x1p-10, 0x1p8) &&
           rescale_fits(double(in(1).scale) / out.scale, 0x1p-10, 0x1p8);
  if (op == "Mul")
    return rescale_fits(double(in(0).scale) * in(1).scale / out.scale, 0x1p-16, 0x1p8);
  if (op == "GlobalAveragePool") {
    const Dims& d = values.at(p.inputs[0]).dims;
    const double r = double(in(0).scale) / out.scale;
    return rescale_fits(r, 0x1p-8, 0x1p8) && rescale_fits(r / double(d[2] * d[3]), 0x1p-32, 0x1p8);
  }
  if (op == "HardSigmoid") {
    const float alpha = p.node->attr_f("alpha", 0.2f), beta = p.node->attr_f("beta", 0.5f);
    const int8::Quantisation t = hard_sigmoid_product(in(0), alpha);
    const int8::Quantisation a = constant_quantisation({alpha}), b = constant_quantisation({beta});
    return rescale_fits(double(in(0).scale) * a.scale / t.scale, 0x1p-16, 0x1p8) &&
           rescale_fits(double(t.scale) / out.scale, 0x1p-10, 0x1p8) &&
           rescale_fits(double(b.scale) / out.scale, 0x1p-10, 0x1p8);
  }
  return true;
}

void XnnpackProgram::Impl::Subgraph::lower_conv(const Planned& p, uint32_t y) {
  const onnx::Node& n = *p.node;
  ConvWeights cw = conv_weights(p, m_.values);
  const uint32_t wid = constant_id(std::move(cw.filter), cw.phys, n);
  const uint32_t bid = constant_id(std::move(cw.bias), {cw.phys[0]}, n);
  define_convolution(subgraph_.get(), p, cw.phys, id_of(p.inputs[0], n), wid, bid, y);
}

std::pair<uint32_t, uint32_t>
XnnpackProgram::Impl::Subgraph::int8_weights(const std::vector<float>& filter, const Dims& phys,
                                             const std::vector<float>& bias, float input_scale,
                                             const onnx::Node& n) {
  const size_t channels = phys[0];
  int8::ChannelWeights w = int8::quantise_per_channel(filter, channels);
  std::vector<int32_t> b = int8::quantise_bias(bias, input_scale, w.scales);
  std::vector<float> bias_scales(channels);
  for (size_t c = 0; c < channels; ++c)
    bias_scales[c] = input_scale * w.scales[c];
  // XNNPACK keeps the scale pointers: they live as long as the weights.
  const float* filter_scale = m_.static_data(std::move(w.scales));
  const float* bias_scale = m_.static_data(std::move(bias_scales));
  uint32_t wid = 0, bid = 0;
  check(xnn_define_channelwise_quantized_tensor_value(
            subgraph_.get(), xnn_datatype_qcint8, filter_scale, phys.size(), 0, phys.data(),
            m_.static_data(m_.statics8, std::move(w.values)), XNN_INVALID_VALUE_ID, 0, &wid),
        &n, "define 8-bit weights");
  const size_t bias_dims[1] = {channels};
  check(xnn_define_channelwise_quantized_tensor_value(
            subgraph_.get(), xnn_datatype_qcint32, bias_scale, 1, 0, bias_dims,
            m_.static_data(m_.statics32, std::move(b)), XNN_INVALID_VALUE_ID, 0, &bid),
        &n, "define 32-bit bias");
  return {wid, bid};
}

// clamp(alpha x + beta, 0, 1): a multiply, then an add that clamps.
void XnnpackProgram::Impl::Subgraph::lower_hard_sigmoid(const Planned& p, uint32_t y) {
  const onnx::Node& n = *p.node;
  const Dims ones(p.out.size(), 1);
  const uint32_t a = constant_id({n.attr_f("alpha", 0.2f)}, ones, n);
  const uint32_t b = constant_id({n.attr_f("beta", 0.5f)}, ones, n);
  const uint32_t t = define(p.out, XNN_INVALID_VALUE_ID, 0, &n);
  check(xnn_define_multiply2(subgraph_.get(), -kInf, kInf, id_of(p.inputs[0], n), a, t, 0), &n,
        "multiply");
  check(xnn_define_add2(subgraph_.get(), 0.0f, 1.0f, t, b, y, 0), &n, "add");
}

// A fully connected layer whose filter is B (or Bᵀ) scaled by alpha and
// whose bias is C scaled by beta.
void XnnpackProgram::Impl::Subgraph::lower_gemm(const Planned& p, uint32_t y) {
  const onnx::Node& n = *p.node;
  ConvWeights gw = gemm_weights(p, m_.values);
  const size_t N = gw.phys[0];
  const uint32_t wid = constant_id(std::move(gw.filter), gw.phys, n);
  const uint32_t bid = constant_id(std::move(gw.bias), {N}, n);
  check(xnn_define_fully_connected(subgraph_.get(), -kInf, kInf, id_of(p.inputs[0], n), wid, bid, y,
                                   0),
        &n, "fully connected");
}

void XnnpackProgram::Impl::Subgraph::lower_max_pool(const Planned& p, uint32_t y) {
  const onnx::Node& n = *p.node;
  const host::ConvShape& s = p.conv;
  check(xnn_define_max_pooling_2d(subgraph_.get(), uint32_t(s.pad_top), uint32_t(p.pad_right),
                                  uint32_t(p.pad_bottom), uint32_t(s.pad_left),
                                  uint32_t(p.kernel_h), uint32_t(p.kernel_w), uint32_t(s.stride_h),
                                  uint32_t(s.stride_w), uint32_t(s.dilation_h),
                                  uint32_t(s.dilation_w), -kInf, kInf, id_of(p.inputs[0], n), y, 0),
        &n, "max pooling");
}

// Nearest-neighbour upsampling by s, for which XNNPACK has no node: a
// depthwise deconvolution of stride s whose s x s kernel is all ones
// copies each input pixel into its s x s block, exactly (one product by 1
// per output value).
void XnnpackProgram::Impl::Subgraph::lower_resize(const Planned& p, uint32_t y) {
  const onnx::Node& n = *p.node;
  const size_t channels = p.out[1], s = p.scale;
  const uint32_t wid =
      constant_id(std::vector<float>(channels * s * s, 1.0f), {channels, s, s, 1}, n);
  const uint32_t bid = constant_id(std::vector<float>(channels, 0.0f), {channels}, n);
  check(xnn_define_deconvolution_2d(subgraph_.get(), 0, 0, 0, 0, 0, 0, uint32_t(s), uint32_t(s),
                                    uint32_t(s), uint32_t(s), 1, 1, uint32_t(channels), 1, 1, -kInf,
                                    kInf, id_of(p.inputs[0], n), wid, bid, y, 0),
        &n, "nearest-neighbour upsampling");
}

// alpha x + beta clamped to [0, 1], in 8 bits: the product's parameters
// follow from the input's, the sum's are the output's.
void XnnpackProgram::Impl::Subgraph::lower_hard_sigmoid_int8(const Planned& p, uint32_t y) {
  const onnx::Node& n = *p.node;
  const float alpha = n.attr_f("alpha", 0.2f), beta = n.attr_f("beta", 0.5f);
  const int8::Quantisation in = *m_.value_quant(p.inputs[0]);
  const Dims ones(p.out.size(), 1);
  const uint32_t a = int8_constant_id({alpha}, ones, n);
  const uint32_t b = int8_constant_id({beta}, ones, n);
  const uint32_t t = define_int8(p.out, hard_sigmoid_product(in, alpha), n);
  check(xnn_define_multiply2(subgraph_.get(), -kInf, kInf, int8_id_of(p.inputs[0], n), a, t, 0), &n,
        "multiply");
  check(xnn_define_add2(subgraph_.get(), 0.0f, 1.0f, t, b, y, 0), &n, "add");
}

void XnnpackProgram::Impl::Subgraph::lower_int8(const Planned& p) {
  const onnx::Node& n = *p.node;
  const std::string& op = n.op_type;
  const std::string& out_name = n.outputs[0];
  const uint32_t y = define_int8(p.out, m_.quant.at(out_name), n);
  xnn_subgraph_t sg = subgraph_.get();
  if (op == "Conv") {
    const uint32_t x = int8_id_of(p.inputs[0], n);
    const float input_scale = m_.value_quant(p.inputs[0])->scale;
    const ConvWeights cw = conv_weights(p, m_.values);
    const auto [wid, bid] = int8_weights(cw.filter, cw.phys, cw.bias, input_scale, n);
    define_convolution(sg, p, cw.phys, x, wid, bid, y);
  } else if (op == "Gemm") { // XNNPACK's 8-bit fully connected takes one weight scale
    const uint32_t x = int8_id_of(p.inputs[0], n);
    const float input_scale = m_.value_quant(p.inputs[0])->scale;
    const ConvWeights gw = gemm_weights(p, m_.values);
    int8::ChannelWeights w = int8::quantise_per_channel(gw.filter, 1);
    const std::vector<float> scales(gw.phys[0], w.scales[0]);
    std::vector<int32_t> b = int8::quantise_bias(gw.bias, input_scale, scales);
    uint32_t wid = 0, bid = 0;
    check(xnn_define_quantized_tensor_value(
              sg, xnn_datatype_qint8, 0, w.scales[0], 2, gw.phys.data(),
              m_.static_data(m_.statics8, std::move(w.values)), XNN_INVALID_VALUE_ID, 0, &wid),
          &n, "define 8-bit weights");
    check(xnn_define_quantized_tensor_value(
              sg, xnn_datatype_qint32, 0, input_scale * scales[0], 1, gw.phys.data(),
              m_.static_data(m_.statics32, std::move(b)), XNN_INVALID_VALUE_ID, 0, &bid),
          &n, "define 32-bit bias");
    check(xnn_define_fully_connected(sg, -kInf, kInf, x, wid, bid, y, 0), &n, "fully connected");
  } else if (op == "Relu" || op == "Clip") {
    check(xnn_define_clamp(sg, p.lo, p.hi, int8_id_of(p.inputs[0], n), y, 0), &n, "clamp");
  } else if (op == "Add") {
    check(xnn_define_add2(sg, -kInf, kInf, int8_operand(p, 0), int8_operand(p, 1), y, 0), &n,
          "add");
  } else if (op == "Mul") {
    check(xnn_define_multiply2(sg, -kInf, kInf, int8_operand(p, 0), int8_operand(p, 1), y, 0), &n,
          "multiply");
  } else if (op == "GlobalAveragePool") {
    check(xnn_define_global_average_pooling_2d(sg, -kInf, kInf, int8_id_of(p.inputs[0], n), y, 0),
          &n, "global average pooling");
  } else if (op == "MaxPool") {
    const host::ConvShape& s = p.conv;
    check(xnn_define_max_pooling_2d(
              sg, uint32_t(s.pad_top), uint32_t(p.pad_right), uint32_t(p.pad_bottom),
              uint32_t(s.pad_left), uint32_t(p.kernel_h), uint32_t(p.kernel_w),
              uint32_t(s.stride_h), uint32_t(s.stride_w), uint32_t(s.dilation_h),
              uint32_t(s.dilation_w), -kInf, kInf, int8_id_of(p.inputs[0], n), y, 0),
          &n, "max pooling");
  } else if (op == "Reshape") {
    const Dims phys = physical(p.out);
    check(xnn_define_static_reshape(sg, phys.size(), phys.data(), int8_id_of(p.inputs[0], n), y, 0),
          &n, "reshape");
  } else if (op == "HardSigmoid") {
    lower_hard_sigmoid_int8(p, y);
  } else if (op == "Sigmoid") {
    check(xnn_define_sigmoid(sg, int8_id_of(p.inputs[0], n), y, 0), &n, "sigmoid");
  } else {
    refuse(n, "no 8-bit XNNPACK lowering");
  }
  qids_[out_name] = y;
  const auto external = ids_.find(out_name); // read outside this run: hand it over in fp32
  if (external != ids_.end())
    check(xnn_define_convert(sg, y, external->second, 0), &n, "convert to fp32");
  ++m_.xnn_node_count;
  ++m_.int8_node_count;
}

void XnnpackProgram::Impl::Subgraph::lower(const Planned& p) {
  if (p.int8) {
    lower_int8(p);
    return;
  }
  const onnx::Node& n = *p.node;
  const std::string& op = n.op_type;
  const std::string& out_name = n.outputs[0];
  if (!ids_.count(out_name))
    ids_[out_name] = define(p.out, XNN_INVALID_VALUE_ID, 0, &n);
  const uint32_t y = ids_[out_name];
  xnn_subgraph_t sg = subgraph_.get();
  if (op == "Conv") {
    lower_conv(p, y);
  } else if (op == "Relu" || op == "Clip") {
    check(xnn_define_clamp(sg, p.lo, p.hi, id_of(p.inputs[0], n), y, 0), &n, "clamp");
  } else if (op == "HardSwish") {
    check(xnn_define_hardswish(sg, id_of(p.inputs[0], n), y, 0), &n, "hardswish");
  } else if (op == "Sigmoid") {
    check(xnn_define_sigmoid(sg, id_of(p.inputs[0], n), y, 0), &n, "sigmoid");
  } else if (op == "HardSigmoid") {
    lower_hard_sigmoid(p, y);
  } else if (op == "Add") {
    check(xnn_define_add2(sg, -kInf, kInf, operand(p, 0), operand(p, 1), y, 0), &n, "add");
  } else if (op == "Mul") {
    check(xnn_define_multiply2(sg, -kInf, kInf, operand(p, 0), operand(p, 1), y, 0), &n,
          "multiply");
  } else if (op == "GlobalAveragePool") {
    check(xnn_define_global_average_pooling_2d(sg, -kInf, kInf, id_of(p.inputs[0], n), y, 0), &n,
          "global average pooling");
  } else if (op == "Gemm") {
    lower_gemm(p, y);
  } else if (op == "MaxPool") {
    lower_max_pool(p, y);
  } else if (op == "Resize") {
    lower_resize(p, y);
  } else if (op == "Reshape") {
    const Dims phys = physical(p.out);
    check(xnn_define_static_reshape(sg, phys.size(), phys.data(), id_of(p.inputs[0], n), y, 0), &n,
          "reshape");
  } else {
    refuse(n, "no XNNPACK lowering");
  }
  ++m_.xnn_node_count;
}

void XnnpackProgram::Impl::emit_xnn(const std::vector<Planned>& planned, size_t from, size_t to,
                                    const std::map<std::string, std::set<size_t>>& consumers,
                                    const std::set<std::string>& graph_outputs) {
  const std::set<std::string> produced = produced_in(planned, from, to);
  if (produced.empty())
    return; // only aliases and dropped nodes
  const std::vector<std::string> ins = read_from_outside(planned, from, to, produced, values);
  const std::vector<std::string> outs =
      expose ? std::vector<std::string>(produced.begin(), produced.end())
             : read_outside(planned, from, to, consumers, graph_outputs);
  Subgraph subgraph(*this, ins.size() + outs.size());
  for (const std::string& name : ins)
    subgraph.add_input(name);
  for (const std::string& name : outs)
    subgraph.add_output(name);
  for (size_t i = from; i < to; ++i)
    if (planned[i].kind == Kind::Xnn)
      subgraph.lower(planned[i]);
  subgraph.finish();
}

bool xnnpack_available(std::string* why) {
  const xnn_status s = initialise();
  if (s != xnn_status_success && why)
    *why = s == xnn_status_unsupported_hardware
               ? "XNNPACK does not support this CPU"
               : "XNNPACK failed to initialise (status " + std::to_string(int(s)) + ")";
  return s == xnn_status_success;
}

XnnpackProgram::XnnpackProgram(const onnx::Graph& g,
                               const std::map<std::string, std::vector<size_t>>& input_dims,
                               const Options& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!xnnpack_available(&why))
    throw XnnpackError(why);
  Impl& m = *impl_;
  m.expose = options.expose_values;
  if (options.int8)
    m.ranges = *options.int8;
  for (const auto& [name, t] : g.constants) {
    Value& v = m.values[name];
    v.constant = &t;
    for (int64_t d : t.dims)
      v.dims.push_back(size_t(d));
  }
  for (const onnx::ValueInfo& in : g.inputs) {
    Value& v = m.values[in.name];
    const auto over = input_dims.find(in.name);
    v.dims = over != input_dims.end() ? over->second : to_dims(in.dims, "input '" + in.name + "'");
    if (v.dims.empty() || v.dims.size() > 6 || bounded_elements(v.dims) == 0 ||
        bounded_elements(v.dims) > kMaxValueElements)
      throw XnnpackError("XNNPACK: input '" + in.name + "' has no usable size");
    (v.dims.size() == 4 ? v.nhwc : v.plain) = m.new_buffer(host::elements(v.dims));
    m.inputs.push_back(in.name);
  }

  std::vector<Planned> planned;
  m.plan(g, planned);

  std::set<std::string> graph_outputs;
  for (const onnx::ValueInfo& out : g.outputs) {
    const std::string r = m.resolve(out.name);
    if (!m.values.count(r))
      throw XnnpackError("XNNPACK: graph output '" + out.name + "' is never computed");
    graph_outputs.insert(r);
    m.output_alias[out.name] = r;
    m.outputs.push_back(out.name);
  }
  // Nodes nothing needs are dropped (XNNPACK cannot run a node whose output
  // no one reads): walk back from the outputs.
  std::set<std::string> needed = graph_outputs;
  for (size_t i = planned.size(); i-- > 0;) {
    Planned& p = planned[i];
    const std::string out =
        p.kind == Kind::Alias ? m.resolve(p.node->outputs[0]) : p.node->outputs[0];
    if (!needed.count(out) && !(p.kind == Kind::Alias && needed.count(p.node->outputs[0]))) {
      if (p.kind != Kind::Alias)
        p.kind = Kind::Dead;
      continue;
    }
    for (const std::string& in : p.inputs)
      needed.insert(in);
  }
  std::map<std::string, std::set<size_t>> consumers;
  for (size_t i = 0; i < planned.size(); ++i)
    if (planned[i].kind != Kind::Dead)
      for (const std::string& in : planned[i].inputs)
        consumers[in].insert(i);
  m.choose_int8(planned, consumers, graph_outputs);

  for (size_t i = 0; i < planned.size();) {
    if (planned[i].kind == Kind::Alias || planned[i].kind == Kind::Dead) {
      ++i;
      continue;
    }
    if (planned[i].kind == Kind::Host) {
      m.emit_host(planned[i++]);
      continue;
    }
    size_t j = i; // a run of XNNPACK nodes (and aliases, which need no node)
    while (j < planned.size() && planned[j].kind != Kind::Host)
      ++j;
    m.emit_xnn(planned, i, j, consumers, graph_outputs);
    i = j;
  }
  for (const std::string& name : graph_outputs)
    m.get(name, true); // rank-4 outputs are read channels-last
  for (auto& [name, v] : m.values)
    v.constant = nullptr; // the graph's tensors: not needed, nor kept, after the build
}

XnnpackProgram::~XnnpackProgram() = default;

size_t XnnpackProgram::Tensor::size() const {
  return host::elements(dims);
}

XnnpackProgram::Tensor XnnpackProgram::input(std::string_view name) {
  if (std::find(impl_->inputs.begin(), impl_->inputs.end(), name) == impl_->inputs.end())
    throw std::out_of_range("XNNPACK program has no input '" + std::string(name) + "'");
  Value& v = impl_->values.at(std::string(name));
  return {impl_->data(v.dims.size() == 4 ? v.nhwc : v.plain), v.dims};
}

XnnpackProgram::Tensor XnnpackProgram::output(std::string_view name) const {
  const auto it = impl_->output_alias.find(name);
  if (it == impl_->output_alias.end())
    throw std::out_of_range("XNNPACK program has no output '" + std::string(name) + "'");
  Value& v = impl_->values.at(it->second);
  return {impl_->data(v.dims.size() == 4 ? v.nhwc : v.plain), v.dims};
}

void XnnpackProgram::run() {
  for (const auto& step : impl_->steps)
    step();
}

std::vector<std::string> XnnpackProgram::value_names() const {
  std::vector<std::string> names;
  for (const auto& [name, v] : impl_->values)
    if (v.plain >= 0 || v.nhwc >= 0)
      names.push_back(name);
  return names;
}

XnnpackProgram::Tensor XnnpackProgram::value(std::string_view name) const {
  const auto it = impl_->values.find(name);
  if (it == impl_->values.end() || (it->second.plain < 0 && it->second.nhwc < 0))
    return {};
  const Value& v = it->second;
  return {impl_->data(v.nhwc >= 0 ? v.nhwc : v.plain), v.dims};
}

void widen_ranges(const XnnpackProgram& exposed, int8::Ranges& ranges) {
  for (const std::string& name : exposed.value_names()) {
    const XnnpackProgram::Tensor t = exposed.value(name);
    float lo = kInf, hi = -kInf;
    for (size_t i = 0; i < t.size(); ++i)
      if (std::isfinite(t.data[i]))
        lo = std::min(lo, t.data[i]), hi = std::max(hi, t.data[i]);
    if (lo > hi)
      continue;
    const auto [it, added] = ranges.emplace(name, int8::Range{lo, hi});
    if (!added)
      it->second = {std::min(it->second.lo, lo), std::max(it->second.hi, hi)};
  }
}

int8::Ranges calibrate(const onnx::Graph& graph,
                       const std::map<std::string, std::vector<size_t>>& input_dims, int runs,
                       const std::function<void(XnnpackProgram&, int)>& fill) {
  XnnpackProgram::Options expose;
  expose.expose_values = true;
  XnnpackProgram program(graph, input_dims, expose);
  int8::Ranges ranges;
  for (int k = 0; k < runs; ++k) {
    fill(program, k);
    program.run();
    widen_ranges(program, ranges);
  }
  return ranges;
}

int XnnpackProgram::int8_nodes() const {
  return impl_->int8_node_count;
}

std::string XnnpackProgram::summary() const {
  const std::string int8 = impl_->int8_node_count > 0
                               ? " (" + std::to_string(impl_->int8_node_count) + " in 8 bits)"
                               : "";
  return std::to_string(impl_->runtimes.size()) + " XNNPACK runtimes (" +
         std::to_string(impl_->xnn_node_count) + " nodes" + int8 + "), " +
         std::to_string(impl_->host_step_count) + " host steps, " +
         std::to_string((impl_->work + 500000) / 1000000) + " M multiply-adds";
}

} // namespace motiontrack
