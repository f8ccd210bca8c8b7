#include "pipeline/detect/object_detector.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <stdexcept>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/detect/model_files.h"
#include "pipeline/detect/onnx/onnx_graph.h"
#include "pipeline/detect/onnx/xnnpack_program.h"

namespace motiontrack {
namespace {

namespace fs = std::filesystem;

constexpr int kStrides[] = {8, 16, 32};
constexpr const char* kModelFile = "yolox_nano.onnx";
constexpr const char* kNamesFile = "coco.names";
constexpr size_t kMaxClassNames = 1000, kMaxClassNameBytes = 64;

// Grid cells of a side x side input over the three strides.
size_t cells_for(int side) {
  size_t n = 0;
  for (int s : kStrides)
    n += size_t(side / s) * size_t(side / s);
  return n;
}

// The model's output must be [1, cells, 5 + classes] for its input.
void check_output_shape(const std::vector<size_t>& dims, int side, size_t classes,
                        const fs::path& file) {
  if (dims.size() != 3 || dims[0] != 1 || dims[1] != cells_for(side) || dims[2] != 5 + classes)
    throw std::runtime_error("YOLOX: " + file.string() + ": the output is not [1, " +
                             std::to_string(cells_for(side)) + ", " + std::to_string(5 + classes) +
                             "] for a " + std::to_string(side) + " x " + std::to_string(side) +
                             " input and " + std::to_string(classes) + " class names");
}

// The side S of the model's input [1, 3, S, S], S a multiple of the
// largest stride.
int square_input_side(const std::vector<int64_t>& dims, const fs::path& file) {
  if (dims.size() != 4 || dims[0] != 1 || dims[1] != 3 || dims[2] <= 0 || dims[2] % 32 != 0 ||
      dims[2] != dims[3])
    throw std::runtime_error("YOLOX: " + file.string() +
                             ": the input is not [1, 3, S, S] with S a multiple of 32");
  return int(dims[2]);
}

class XnnpackYolox final : public ObjectDetector {
public:
  XnnpackYolox(const ObjectDetectorParams& p, std::vector<std::string> names, const fs::path& file,
               std::unique_ptr<XnnpackProgram> program)
      : ObjectDetector(p, std::move(names)), program_(std::move(program)) {
    const auto& dims = program_->input("images").dims;
    side_ = square_input_side(std::vector<int64_t>(dims.begin(), dims.end()), file);
    check_output_shape(program_->output("output").dims, side_, class_names().size(), file);
  }

  std::string backend() const override { return "xnnpack"; }
  cv::Mat input() override { // NHWC [1, S, S, 3]: an HWC image's own order
    return cv::Mat(side_, side_, CV_32FC3, program_->input("images").data);
  }
  const float* run() override {
    program_->run();
    return program_->output("output").data;
  }

private:
  std::unique_ptr<XnnpackProgram> program_;
};

class OpenCvYolox final : public ObjectDetector {
public:
  OpenCvYolox(const ObjectDetectorParams& p, std::vector<std::string> names, const fs::path& file)
      : ObjectDetector(p, std::move(names)) {
    const std::string bytes = read_onnx_for_opencv(file);
    try {
      net_ = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
    } catch (const cv::Exception& e) {
      throw std::runtime_error("YOLOX: OpenCV cannot load " + file.string() + ": " + e.what());
    }
    const onnx::Graph g = onnx::read_graph(bytes); // the rewrite leaves the inputs as they are
    if (g.inputs.size() != 1)
      throw std::runtime_error("YOLOX: " + file.string() + ": one input expected");
    side_ = square_input_side(g.inputs[0].dims, file);
    input_.create(side_, side_, CV_32FC3);
  }

  std::string backend() const override { return "opencv"; }
  cv::Mat input() override { return input_; }
  const float* run() override {
    net_.setInput(cv::dnn::blobFromImage(input_, 1.0, cv::Size(), cv::Scalar(), false, false));
    output_ = net_.forward();
    if (output_.total() != cells_for(side_) * (5 + class_names().size()))
      throw std::runtime_error("YOLOX: OpenCV's output has an unexpected size");
    return output_.ptr<float>();
  }

private:
  cv::dnn::Net net_;
  cv::Mat input_, output_;
};

std::unique_ptr<XnnpackProgram> xnnpack_program(const fs::path& file) {
  const onnx::Graph g = onnx::read_graph(read_model_file(file));
  try {
    return std::make_unique<XnnpackProgram>(g);
  } catch (const XnnpackError& e) {
    throw XnnpackError(file.string() + ": " + e.what());
  }
}

// Candidates in cells [first, first + n) of one stride's grid.
void decode_stride(const float* raw, size_t first, int stride, int grid, size_t classes,
                   const Letterbox& lb, float min_score, std::vector<ObjectDetection>& out) {
  const size_t row = 5 + classes;
  for (int gy = 0; gy < grid; ++gy)
    for (int gx = 0; gx < grid; ++gx) {
      const float* r = raw + (first + size_t(gy) * size_t(grid) + size_t(gx)) * row;
      const float* best = std::max_element(r + 5, r + row);
      const float score = r[4] * *best;
      if (!(score >= min_score) || !std::all_of(r, r + 4, [](float v) { return std::isfinite(v); }))
        continue; // a NaN anywhere is never kept

      const double cx = (r[0] + gx) * stride, cy = (r[1] + gy) * stride;
      const double w = std::exp(std::min(r[2], 20.0f)) * stride;
      const double h = std::exp(std::min(r[3], 20.0f)) * stride;
      const double x0 = std::clamp((cx - w / 2) / lb.scale, 0.0, double(lb.frame.width));
      const double y0 = std::clamp((cy - h / 2) / lb.scale, 0.0, double(lb.frame.height));
      const double x1 = std::clamp((cx + w / 2) / lb.scale, 0.0, double(lb.frame.width));
      const double y1 = std::clamp((cy + h / 2) / lb.scale, 0.0, double(lb.frame.height));
      if (x1 - x0 < 1 || y1 - y0 < 1)
        continue;
      out.push_back({{x0, y0, x1 - x0, y1 - y0}, int(best - (r + 5)), score});
    }
}

} // namespace

Letterbox letterbox(const cv::Mat& bgr, cv::Mat& input) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("letterbox: the frame is not 8-bit BGR");
  if (input.type() != CV_32FC3 || input.rows != input.cols || input.rows <= 0)
    throw std::invalid_argument("letterbox: the input is not a square CV_32FC3 buffer");
  Letterbox lb;
  lb.side = input.rows;
  lb.frame = bgr.size();
  lb.scale = std::min(double(lb.side) / bgr.cols, double(lb.side) / bgr.rows);
  const cv::Size scaled(std::max(1, int(bgr.cols * lb.scale)),
                        std::max(1, int(bgr.rows * lb.scale)));
  input.setTo(cv::Scalar::all(114));
  cv::Mat resized;
  cv::resize(bgr, resized, scaled, 0, 0, cv::INTER_LINEAR);
  cv::Mat roi = input(cv::Rect(cv::Point(0, 0), scaled));
  resized.convertTo(roi, CV_32F); // in place: roi keeps its size and type
  return lb;
}

std::vector<ObjectDetection> suppress_overlaps(std::vector<ObjectDetection> d, float iou_above) {
  std::stable_sort(d.begin(), d.end(), [](const ObjectDetection& a, const ObjectDetection& b) {
    return a.score > b.score;
  });
  std::vector<ObjectDetection> kept;
  for (const ObjectDetection& c : d) {
    const bool covered = std::any_of(kept.begin(), kept.end(), [&](const ObjectDetection& k) {
      return k.class_id == c.class_id && iou(k.box, c.box) > iou_above;
    });
    if (!covered)
      kept.push_back(c);
  }
  return kept;
}

std::vector<ObjectDetection> decode_yolox(const float* raw, size_t cells, size_t classes,
                                          const Letterbox& lb, float min_score, float nms_iou) {
  if (cells != cells_for(lb.side) || classes == 0)
    throw std::invalid_argument("decode_yolox: the output does not fit the input's grid");
  std::vector<ObjectDetection> candidates;
  size_t first = 0;
  for (int s : kStrides) {
    const int grid = lb.side / s;
    decode_stride(raw, first, s, grid, classes, lb, min_score, candidates);
    first += size_t(grid) * size_t(grid);
  }
  // Suppression is quadratic in the candidates: only the best few go in.
  if (candidates.size() > 4 * kMaxObjectDetections) {
    std::nth_element(candidates.begin(), candidates.begin() + 4 * kMaxObjectDetections,
                     candidates.end(),
                     [](const auto& a, const auto& b) { return a.score > b.score; });
    candidates.resize(4 * kMaxObjectDetections);
  }
  std::vector<ObjectDetection> kept = suppress_overlaps(std::move(candidates), nms_iou);
  if (kept.size() > kMaxObjectDetections)
    kept.resize(kMaxObjectDetections);
  return kept;
}

std::string unknown_class(const std::vector<std::string>& known,
                          const std::vector<std::string>& asked) {
  for (const std::string& c : asked)
    if (std::find(known.begin(), known.end(), c) == known.end())
      return "'" + c.substr(0, 64) +
             "' is not a class of the object detector (e.g. person, car, bicycle; the list: " +
             kNamesFile + " beside its model)";
  return {};
}

std::vector<std::string> read_class_names(const std::string& file) {
  std::error_code ec;
  const auto bytes = fs::file_size(file, ec);
  if (ec || bytes > kMaxClassNames * (kMaxClassNameBytes + 2))
    throw std::runtime_error(file + ": missing, unreadable or too large for a list of class names");
  std::ifstream in(file);
  std::vector<std::string> names;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    const bool printable = std::all_of(line.begin(), line.end(),
                                       [](unsigned char c) { return c >= 0x20 && c < 0x7f; });
    if (line.empty() || line.size() > kMaxClassNameBytes || !printable)
      throw std::runtime_error(file + ":" + std::to_string(n) + ": a class name is 1 to " +
                               std::to_string(kMaxClassNameBytes) + " printable characters");
    names.push_back(line);
  }
  if (names.empty() || names.size() > kMaxClassNames)
    throw std::runtime_error(file + ": 1 to " + std::to_string(kMaxClassNames) +
                             " class names expected");
  return names;
}

size_t ObjectDetector::cells() const {
  return cells_for(side_);
}

int ObjectDetector::class_id(const std::string& name) const {
  const auto it = std::find(class_names_.begin(), class_names_.end(), name);
  return it == class_names_.end() ? -1 : int(it - class_names_.begin());
}

std::vector<ObjectDetection> ObjectDetector::detect(const cv::Mat& bgr) {
  cv::Mat in = input();
  const Letterbox lb = letterbox(bgr, in);
  const float* raw = run();
  return decode_yolox(raw, cells(), class_names_.size(), lb, params_.min_score, params_.nms_iou);
}

std::unique_ptr<ObjectDetector> ObjectDetector::create(const ObjectDetectorParams& params) {
  if (!(params.min_score >= 0 && params.min_score <= 1) ||
      !(params.nms_iou >= 0 && params.nms_iou <= 1))
    throw std::invalid_argument("YOLOX: min_score and nms_iou must be in [0, 1]");
  const fs::path dir(params.model_dir);
  const fs::path model = dir / kModelFile;
  std::vector<std::string> names = read_class_names((dir / kNamesFile).string());
  if (params.backend == "opencv")
    return std::make_unique<OpenCvYolox>(params, std::move(names), model);
  if (params.backend != "xnnpack" && params.backend != "auto")
    throw std::invalid_argument("YOLOX: backend '" + params.backend +
                                "' is not auto, xnnpack or opencv");
  try {
    return std::make_unique<XnnpackYolox>(params, names, model, xnnpack_program(model));
  } catch (const XnnpackError&) {
    if (params.backend == "xnnpack")
      throw;
    return std::make_unique<OpenCvYolox>(params, std::move(names), model);
  }
}

} // namespace motiontrack
