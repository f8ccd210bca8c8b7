#include "pipeline/detect/nanotrack_nets.h"

#include <cstring>
#include <stdexcept>

#include <opencv2/dnn.hpp>

#include "pipeline/detect/model_files.h"
#include "pipeline/detect/onnx/host_ops.h"
#include "pipeline/detect/onnx/onnx_graph.h"
#include "pipeline/detect/onnx/xnnpack_program.h"

namespace motiontrack {
namespace {

namespace fs = std::filesystem;

fs::path head_file(const fs::path& dir) {
  const fs::path head = nanotrack_head_file(dir);
  return head.empty() ? dir / "upstream-head.onnx" : head;
}

void require_file(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec))
    throw std::runtime_error("NanoTrack: model file not found: " + file.string());
}

class OpenCvNets final : public NanoTrackNets {
public:
  OpenCvNets(const fs::path& dir, const std::string& target) : target_(target) {
    backbone_ = load(dir / "backbone.onnx");
    head_ = load(head_file(dir));
    for (cv::dnn::Net* net : {&backbone_, &head_})
      set_target(*net, target);
  }

  std::string backend() const override { return target_; }

  cv::Mat template_features(const cv::Mat& crop) override { return backbone(crop).clone(); }

  cv::Mat search_input() override {
    input_.create(255, 255, CV_32FC3);
    return input_;
  }

  NanoTrackMaps search(const cv::Mat& crop, const cv::Mat& zf) override {
    const cv::Mat xf = backbone(crop);
    head_.setInput(zf, "input1");
    head_.setInput(xf, "input2");
    head_.forward(outs_, std::vector<cv::String>{"output1", "output2"});
    if (outs_.size() != 2 || outs_[0].dims != 4 || outs_[0].size[1] != 2 || outs_[1].size[1] != 4)
      throw std::runtime_error("NanoTrack head: outputs are not [1,2,n,n] and [1,4,n,n]");
    return {outs_[0].ptr<float>(), outs_[1].ptr<float>(), outs_[0].size[2]};
  }

private:
  static cv::dnn::Net load(const fs::path& file) {
    require_file(file);
    try {
      const std::string bytes = read_onnx_for_opencv(file);
      cv::dnn::Net net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
      if (net.empty())
        throw std::runtime_error("empty network");
      return net;
    } catch (const std::exception& e) {
      throw std::runtime_error("NanoTrack: cannot load model " + file.string() + ": " + e.what());
    }
  }

  static void set_target(cv::dnn::Net& net, const std::string& target) {
    if (target == "opencv") {
      net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
      net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    } else if (target == "opencl") {
      net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
      net.setPreferableTarget(cv::dnn::DNN_TARGET_OPENCL);
    } else if (target == "cuda") {
      net.setPreferableBackend(cv::dnn::DNN_BACKEND_CUDA);
      net.setPreferableTarget(cv::dnn::DNN_TARGET_CUDA);
    } else {
      throw std::runtime_error("NanoTrack: unknown OpenCV DNN target '" + target + "'");
    }
  }

  cv::Mat backbone(const cv::Mat& crop) {
    backbone_.setInput(
        cv::dnn::blobFromImage(crop, 1.0, cv::Size(), cv::Scalar(), false, false, CV_32F), "input");
    return backbone_.forward(); // the net reuses this buffer
  }

  std::string target_;
  cv::Mat input_;
  cv::dnn::Net backbone_, head_;
  std::vector<cv::Mat> outs_;
};

class XnnpackNets final : public NanoTrackNets {
public:
  explicit XnnpackNets(const fs::path& dir) {
    const onnx::Graph backbone = read(dir / "backbone.onnx"), head = read(head_file(dir));
    template_ = build(backbone, dir / "backbone.onnx", {{"input", {1, 3, 127, 127}}});
    search_ = build(backbone, dir / "backbone.onnx", {{"input", {1, 3, 255, 255}}});
    head_ = build(head, head_file(dir), head_inputs());
    const auto cls = head_->output("output1").dims, loc = head_->output("output2").dims;
    if (cls.size() != 4 || loc.size() != 4 || cls[1] != 2 || loc[1] != 4 || cls[2] != cls[3] ||
        loc[2] != cls[2] || loc[3] != cls[3])
      throw std::runtime_error("NanoTrack head " + head_file(dir).string() +
                               ": outputs are not [1,2,n,n] and [1,4,n,n]");
    n_ = int(cls[2]);
    cls_.resize(2 * cls[2] * cls[3]);
    loc_.resize(4 * cls[2] * cls[3]);
  }

  std::string backend() const override { return "xnnpack"; }

  cv::Mat template_features(const cv::Mat& crop) override {
    run_backbone(*template_, crop);
    const auto out = template_->output("output");
    cv::Mat features(1, int(out.size()), CV_32F);
    std::memcpy(features.ptr<float>(), out.data, out.size() * sizeof(float));
    return features;
  }

  cv::Mat search_input() override {
    const auto in = search_->input("input");
    return cv::Mat(int(in.dims[2]), int(in.dims[3]), CV_32FC3, in.data); // NHWC
  }

  NanoTrackMaps search(const cv::Mat& crop, const cv::Mat& zf) override {
    run_backbone(*search_, crop);
    copy(search_->output("output"), head_->input("input2"));
    const auto z = head_->input("input1");
    if (zf.type() != CV_32F || zf.total() != z.size())
      throw std::logic_error("NanoTrack: a template made by another backend or model");
    std::memcpy(z.data, zf.ptr<float>(), z.size() * sizeof(float));
    head_->run();
    // NHWC [1, n, n, k] -> channel-major [k, n, n] for the post-processing.
    const auto cls = head_->output("output1"), loc = head_->output("output2");
    host::nhwc_to_nchw(cls.data, cls.dims, cls_.data());
    host::nhwc_to_nchw(loc.data, loc.dims, loc_.data());
    return {cls_.data(), loc_.data(), n_};
  }

private:
  static onnx::Graph read(const fs::path& file) {
    require_file(file);
    try {
      return onnx::read_graph(read_model_file(file));
    } catch (const std::exception& e) {
      throw std::runtime_error("NanoTrack: cannot load model " + file.string() + ": " + e.what());
    }
  }

  static std::unique_ptr<XnnpackProgram>
  build(const onnx::Graph& g, const fs::path& file,
        const std::map<std::string, std::vector<size_t>>& inputs) {
    try {
      return std::make_unique<XnnpackProgram>(g, inputs);
    } catch (const XnnpackError& e) {
      throw XnnpackError(file.string() + ": " + e.what());
    }
  }

  // The head's inputs are the backbone's outputs at 127 and 255.
  std::map<std::string, std::vector<size_t>> head_inputs() const {
    return {{"input1", template_->output("output").dims},
            {"input2", search_->output("output").dims}};
  }

  static void copy(const XnnpackProgram::Tensor& from, const XnnpackProgram::Tensor& to) {
    if (from.dims != to.dims)
      throw std::logic_error("NanoTrack: backbone output does not fit the head's input");
    std::memcpy(to.data, from.data, from.size() * sizeof(float));
  }

  static void run_backbone(XnnpackProgram& program, const cv::Mat& crop) {
    const auto in = program.input("input"); // NHWC: the crop's own HWC order
    const int side = int(in.dims[2]);
    if (crop.rows != side || crop.cols != side || crop.channels() != 3)
      throw std::invalid_argument("NanoTrack: crop is not " + std::to_string(side) + "x" +
                                  std::to_string(side) + " BGR");
    if (crop.data != reinterpret_cast<const uchar*>(in.data) || crop.type() != CV_32FC3) {
      cv::Mat wrapped(side, side, CV_32FC3, in.data);
      crop.convertTo(wrapped, CV_32F); // writes in place: same size and type
      if (wrapped.data != reinterpret_cast<uchar*>(in.data))
        throw std::logic_error("NanoTrack: crop conversion reallocated");
    }
    program.run();
  }

  std::unique_ptr<XnnpackProgram> template_, search_, head_;
  std::vector<float> cls_, loc_;
  int n_ = 0;
};

} // namespace

std::unique_ptr<NanoTrackNets> make_opencv_nets(const fs::path& dir, const std::string& target) {
  return std::make_unique<OpenCvNets>(dir, target);
}

std::unique_ptr<NanoTrackNets> make_xnnpack_nets(const fs::path& dir) {
  return std::make_unique<XnnpackNets>(dir);
}

} // namespace motiontrack
