// NanoTrack's two networks (backbone, head) as one backend runs them:
// OpenCV DNN (the reference; CPU, OpenCL or CUDA) or XNNPACK (the fast CPU
// path). The detector's post-processing is the same for both; only this
// part differs. Internal to pipeline/.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace motiontrack {

// The head's outputs, channel-major: cls [2, n, n] (background, target
// logits) and loc [4, n, n] (l, t, r, b distances in crop pixels).
struct NanoTrackMaps {
  const float* cls = nullptr;
  const float* loc = nullptr;
  int n = 0;
};

class NanoTrackNets {
public:
  virtual ~NanoTrackNets() = default;
  // "xnnpack", "opencv", "opencl" or "cuda".
  virtual std::string backend() const = 0;
  // The backbone's features of a 127 x 127 template crop (CV_8UC3 or
  // CV_32FC3), in this backend's own layout: only this backend reads them.
  virtual cv::Mat template_features(const cv::Mat& crop) = 0;
  // A 255 x 255 CV_32FC3 buffer to crop the search region into: the
  // network's own input where the backend has one in host memory, so that
  // search() reads the crop where it was written.
  virtual cv::Mat search_input() = 0;
  // The maps for a 255 x 255 search crop (CV_8UC3 or CV_32FC3; at best
  // search_input() itself) against a template's features; valid until the
  // next call.
  virtual NanoTrackMaps search(const cv::Mat& crop, const cv::Mat& template_features) = 0;
};

// Throw std::runtime_error (XnnpackError for a graph XNNPACK cannot run)
// naming the file and what is wrong.
std::unique_ptr<NanoTrackNets> make_opencv_nets(const std::filesystem::path& dir,
                                                const std::string& target);
std::unique_ptr<NanoTrackNets> make_xnnpack_nets(const std::filesystem::path& dir);

} // namespace motiontrack
