#include "pipeline/live/frame_source.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace motiontrack {

namespace fs = std::filesystem;

int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

const char* to_string(SourceKind k) {
  switch (k) {
  case SourceKind::Auto:
    return "auto";
  case SourceKind::File:
    return "file";
  case SourceKind::Rtsp:
    return "rtsp";
  case SourceKind::V4l2:
    return "v4l2";
  case SourceKind::Folder:
    return "folder";
  case SourceKind::Synthetic:
    return "synthetic";
  }
  return "?";
}

SourceKind source_kind_from_string(const std::string& s) {
  for (SourceKind k : {SourceKind::Auto, SourceKind::File, SourceKind::Rtsp, SourceKind::V4l2,
                       SourceKind::Folder, SourceKind::Synthetic})
    if (s == to_string(k))
      return k;
  throw std::invalid_argument("unknown source kind '" + s +
                              "' (expected auto, file, rtsp, v4l2, folder, synthetic)");
}

SourceKind resolve_kind(const SourceParams& p) {
  if (p.kind != SourceKind::Auto)
    return p.kind;
  if (p.uri == "synthetic")
    return SourceKind::Synthetic;
  if (p.uri.rfind("rtsp://", 0) == 0 || p.uri.rfind("rtsps://", 0) == 0)
    return SourceKind::Rtsp;
  if (p.uri.rfind("/dev/video", 0) == 0)
    return SourceKind::V4l2;
  std::error_code ec;
  if (fs::is_directory(p.uri, ec))
    return SourceKind::Folder;
  return SourceKind::File;
}

namespace {

// Paces reads of a recorded source at its frame rate (realtime: true), so
// that it behaves like a camera; frames are due at start + n / fps.
class Pacer {
public:
  void start() { start_ns_ = steady_now_ns(); }
  void wait_for(int64_t number, double fps) const {
    const int64_t due = start_ns_ + int64_t(double(number) * 1e9 / fps);
    const int64_t now = steady_now_ns();
    if (due > now)
      std::this_thread::sleep_for(std::chrono::nanoseconds(due - now));
  }

private:
  int64_t start_ns_ = 0;
};

// OpenCV's FFmpeg backend reads its demuxer options from an environment
// variable at open time; this lock keeps two capture threads that open
// RTSP streams with different transports from racing on it.
std::mutex& ffmpeg_options_lock() {
  static std::mutex m;
  return m;
}

// Video files, RTSP and V4L2 cameras, through cv::VideoCapture (FFmpeg for
// files and RTSP, V4L2 for cameras).
class VideoCaptureSource final : public FrameSource {
public:
  VideoCaptureSource(const SourceParams& p, SourceKind kind) : p_(p), kind_(kind) {}

  bool open(std::string& error) override {
    close();
    const bool network = kind_ == SourceKind::Rtsp;
    std::vector<int> props;
    if (kind_ != SourceKind::File)
      props = {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, int(p_.open_timeout_s * 1000),
               cv::CAP_PROP_READ_TIMEOUT_MSEC, int(p_.read_timeout_s * 1000)};
    if (kind_ == SourceKind::V4l2) {
      cap_.open(p_.uri, cv::CAP_V4L2, props);
    } else if (network) {
      std::lock_guard lock(ffmpeg_options_lock());
      const std::string opts = "rtsp_transport;" + p_.rtsp_transport;
      ::setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", opts.c_str(), 1);
      cap_.open(p_.uri, cv::CAP_FFMPEG, props);
      ::unsetenv("OPENCV_FFMPEG_CAPTURE_OPTIONS");
    } else {
      std::error_code ec;
      if (!fs::exists(p_.uri, ec)) {
        error = "no such file: " + p_.uri;
        return false;
      }
      cap_.open(p_.uri, cv::CAP_FFMPEG);
    }
    if (!cap_.isOpened()) {
      error = std::string("cannot open ") + to_string(kind_) + " source " + p_.uri;
      return false;
    }
    info_.size = {int(cap_.get(cv::CAP_PROP_FRAME_WIDTH)),
                  int(cap_.get(cv::CAP_PROP_FRAME_HEIGHT))};
    const double fps = cap_.get(cv::CAP_PROP_FPS);
    info_.fps = p_.fps > 0 ? p_.fps : (fps > 0 && fps < 1000 ? fps : 25);
    info_.live = kind_ != SourceKind::File || p_.realtime;
    number_ = 0;
    first_ns_ = -1;
    pacer_.start();
    return true;
  }

  SourceInfo info() const override { return info_; }

  ReadStatus read(CapturedFrame& out, std::string& error) override {
    if (kind_ == SourceKind::File && p_.realtime)
      pacer_.wait_for(number_, info_.fps);
    read_start_ns_ = steady_now_ns();
    if (!cap_.read(out.bgr) || out.bgr.empty()) {
      if (kind_ == SourceKind::File && p_.loop && number_ > 0) {
        // Start the file again; media time goes on from where it was.
        loop_offset_s_ += double(number_ - loop_start_) / info_.fps;
        loop_start_ = number_;
        cap_.set(cv::CAP_PROP_POS_FRAMES, 0);
        if (cap_.read(out.bgr) && !out.bgr.empty())
          return finish(out);
      }
      if (kind_ == SourceKind::File)
        return ReadStatus::End;
      error = std::string(to_string(kind_)) + " source " + p_.uri + ": read failed (stream lost)";
      return ReadStatus::Error;
    }
    return finish(out);
  }

  void close() override {
    if (cap_.isOpened())
      cap_.release();
  }

private:
  ReadStatus finish(CapturedFrame& out) {
    out.capture_ns = steady_now_ns();
    out.decode_ns = out.capture_ns - read_start_ns_;
    out.number = number_++;
    if (kind_ == SourceKind::File) {
      // Media time from the frame count: exact for constant-rate files.
      out.media_s = loop_offset_s_ + double(out.number - loop_start_) / info_.fps;
    } else {
      // Live: the wall clock is the stream's clock (StreamCapture makes it
      // continuous across reconnects).
      if (first_ns_ < 0)
        first_ns_ = out.capture_ns;
      out.media_s = double(out.capture_ns - first_ns_) * 1e-9;
    }
    return ReadStatus::Ok;
  }

  SourceParams p_;
  SourceKind kind_;
  cv::VideoCapture cap_;
  SourceInfo info_;
  int64_t number_ = 0, first_ns_ = -1, loop_start_ = 0, read_start_ns_ = 0;
  double loop_offset_s_ = 0;
  Pacer pacer_;
};

// A folder of images (jpg, png, bmp...), in file-name order. An image that
// does not decode is skipped and reported; the sequence goes on.
class FolderSource final : public FrameSource {
public:
  static constexpr size_t kProbeImages = 16;
  explicit FolderSource(const SourceParams& p) : p_(p) {}

  bool open(std::string& error) override {
    files_.clear();
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(p_.uri, ec)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp" || ext == ".ppm")
        files_.push_back(e.path().string());
    }
    if (ec) {
      error = "cannot list folder " + p_.uri + ": " + ec.message();
      return false;
    }
    if (files_.empty()) {
      error = "folder " + p_.uri + " holds no images (.jpg, .png, .bmp, .ppm)";
      return false;
    }
    std::sort(files_.begin(), files_.end());
    // The frame size from the first image that decodes; those before it are
    // skipped when read, as any corrupt image is. A folder where none of the
    // first kProbeImages decodes is not a video.
    cv::Mat first;
    for (size_t i = 0; i < std::min(files_.size(), kProbeImages) && first.empty(); ++i)
      first = cv::imread(files_[i], cv::IMREAD_COLOR);
    if (first.empty()) {
      error = "none of the first " + std::to_string(std::min(files_.size(), kProbeImages)) +
              " images of " + p_.uri + " decodes (" + files_.front() + ", ...)";
      return false;
    }
    info_.size = first.size();
    info_.fps = p_.fps > 0 ? p_.fps : 25;
    info_.live = p_.realtime;
    next_ = 0;
    number_ = 0;
    pacer_.start();
    return true;
  }

  SourceInfo info() const override { return info_; }

  ReadStatus read(CapturedFrame& out, std::string& error) override {
    if (next_ >= files_.size()) {
      if (!p_.loop)
        return ReadStatus::End;
      next_ = 0;
    }
    if (p_.realtime)
      pacer_.wait_for(number_, info_.fps);
    const std::string& file = files_[next_++];
    const int64_t t0 = steady_now_ns();
    out.bgr = cv::imread(file, cv::IMREAD_COLOR);
    const int64_t number = number_++;
    if (out.bgr.empty()) {
      error = "cannot decode " + file + " (skipped)";
      return ReadStatus::Skipped;
    }
    out.capture_ns = steady_now_ns();
    out.decode_ns = out.capture_ns - t0;
    out.number = number;
    out.media_s = double(number) / info_.fps;
    return ReadStatus::Ok;
  }

  void close() override {}

private:
  SourceParams p_;
  std::vector<std::string> files_;
  size_t next_ = 0;
  int64_t number_ = 0;
  SourceInfo info_;
  Pacer pacer_;
};

// The built-in synthetic scene (seeded; ground truth known), paced at its
// frame rate when realtime.
class SyntheticSource final : public FrameSource {
public:
  explicit SyntheticSource(const SourceParams& p) : p_(p) {}

  bool open(std::string& error) override {
    if (!scene_) {
      try {
        scene_ = std::make_unique<SyntheticScene>(p_.synthetic);
      } catch (const std::exception& e) { // too large to allocate: the stream fails alone
        error = e.what();
        return false;
      }
    }
    info_.size = {p_.synthetic.width, p_.synthetic.height};
    info_.fps = p_.fps > 0 ? p_.fps : 25;
    info_.live = p_.realtime;
    number_ = 0;
    pacer_.start();
    return true;
  }
  SourceInfo info() const override { return info_; }

  ReadStatus read(CapturedFrame& out, std::string&) override {
    const int frames = p_.synthetic.frames;
    if (!p_.loop && number_ >= frames)
      return ReadStatus::End;
    if (p_.realtime)
      pacer_.wait_for(number_, info_.fps);
    const int64_t t0 = steady_now_ns();
    scene_->render(int(number_ % frames), out.bgr);
    out.capture_ns = steady_now_ns();
    out.decode_ns = out.capture_ns - t0;
    out.number = number_++;
    out.media_s = double(out.number) / info_.fps;
    return ReadStatus::Ok;
  }
  void close() override {}

  const SyntheticScene& scene() const { return *scene_; }

private:
  SourceParams p_;
  std::unique_ptr<SyntheticScene> scene_;
  SourceInfo info_;
  int64_t number_ = 0;
  Pacer pacer_;
};

} // namespace

std::unique_ptr<FrameSource> FrameSource::create(const SourceParams& params) {
  const SourceKind kind = resolve_kind(params);
  if (params.rtsp_transport != "tcp" && params.rtsp_transport != "udp")
    throw std::invalid_argument("rtsp_transport must be tcp or udp, not '" + params.rtsp_transport +
                                "'");
  switch (kind) {
  case SourceKind::Folder:
    return std::make_unique<FolderSource>(params);
  case SourceKind::Synthetic:
    return std::make_unique<SyntheticSource>(params);
  default:
    return std::make_unique<VideoCaptureSource>(params, kind);
  }
}

} // namespace motiontrack
