// Objects of known classes found in a whole frame, so that tracks can start
// where nobody drew a box: YOLOX-nano (COCO's 80 classes, a 416 x 416
// input). Two backends behind one interface, as NanoTrack has: XNNPACK
// through the project's own ONNX converter (the fast CPU path) and OpenCV
// DNN (the reference). The letterbox and the decoding are the same for
// both and are plain functions, tested on their own.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/common/geometry.h"

namespace motiontrack {

struct ObjectDetection {
  Box box;          // frame pixels, clipped to the frame
  int class_id = 0; // index into ObjectDetector::class_names()
  float score = 0;  // objectness x the class's probability, in [0, 1]
};

struct ObjectDetectorParams {
  std::string model_dir;        // holds yolox_nano.onnx and coco.names
  std::string backend = "auto"; // auto (XNNPACK where it runs the model) | xnnpack | opencv
  float min_score = 0.3f;       // a detection's score at least this
  float nms_iou = 0.45f;        // of two of one class overlapping more, the lower goes
};

// Where a frame lies in the square network input: scaled by `scale` into
// its top-left corner, the rest grey (114), as YOLOX was trained.
struct Letterbox {
  double scale = 1;
  int side = 0;
  cv::Size frame;
};

// The frame (8-bit BGR) into `input`, a side x side CV_32FC3 BGR 0..255
// buffer the caller owns (the network's own input, where it has one).
Letterbox letterbox(const cv::Mat& bgr, cv::Mat& input);

// The largest number of detections one frame yields; more candidates than
// this keep the best-scored.
constexpr size_t kMaxObjectDetections = 300;

// YOLOX's raw output for a letterboxed frame: one row of 5 + classes
// values per grid cell of strides 8, 16 and 32 (row by row within each),
// x, y, log w, log h in cells, then objectness and each class's
// probability. Decoded: centre (x + column) x stride, size exp(log w) x
// stride, back in frame pixels and clipped to the frame; each cell's best
// class kept where objectness x its probability reaches min_score; then,
// per class, greedy non-maximum suppression at nms_iou. Best first.
std::vector<ObjectDetection> decode_yolox(const float* raw, size_t cells, size_t classes,
                                          const Letterbox& lb, float min_score, float nms_iou);

// Greedy non-maximum suppression per class: best first, a detection that
// overlaps a kept one of its class by more than `iou_above` goes.
std::vector<ObjectDetection> suppress_overlaps(std::vector<ObjectDetection> detections,
                                               float iou_above);

// Not thread-safe (the network's buffers are its own): one per worker.
class ObjectDetector {
public:
  // Loads the model and its class names; throws std::runtime_error naming
  // the file (or the node XNNPACK cannot run, under backend xnnpack).
  static std::unique_ptr<ObjectDetector> create(const ObjectDetectorParams& params);
  virtual ~ObjectDetector() = default;

  // Virtual for tests that decide what is found (a detector of their own).
  virtual std::vector<ObjectDetection> detect(const cv::Mat& bgr);
  // "xnnpack" or "opencv".
  virtual std::string backend() const = 0;
  const std::vector<std::string>& class_names() const { return class_names_; }
  // The class's index in class_names(), or -1.
  int class_id(const std::string& name) const;

  // The network alone, for the parity test and the benchmark: its raw
  // output [cells, 5 + classes] for the letterboxed input().
  virtual cv::Mat input() = 0;
  virtual const float* run() = 0;
  int input_side() const { return side_; }
  size_t cells() const;

protected:
  ObjectDetector(const ObjectDetectorParams& params, std::vector<std::string> class_names)
      : params_(params), class_names_(std::move(class_names)) {}
  int side_ = 0; // the input's, set by the backend once its model is loaded

private:
  ObjectDetectorParams params_;
  std::vector<std::string> class_names_;
};

// Why `asked` cannot all be found among `known` ("'unicorn' is not a class
// of the object detector ..."), naming the first that is not; "" when all are.
std::string unknown_class(const std::vector<std::string>& known,
                          const std::vector<std::string>& asked);

// The class names of a model folder (coco.names: one per line, at most
// 1000 of at most 64 printable characters). Throws naming file and line.
std::vector<std::string> read_class_names(const std::string& file);

} // namespace motiontrack
