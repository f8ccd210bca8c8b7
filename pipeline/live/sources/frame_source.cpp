#include "pipeline/live/sources/frame_source.h"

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

#include "pipeline/live/sources/ffmpeg_video.h"
#include "pipeline/live/sources/image_header.h"

namespace motiontrack {

namespace fs = std::filesystem;

int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int64_t thread_cpu_ns() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return int64_t(t.tv_sec) * 1000000000 + t.tv_nsec;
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

// What a video source reads its frames from.
class VideoReader {
public:
  virtual ~VideoReader() = default;
  virtual bool open(std::string& error) = 0;
  virtual VideoRead read(cv::Mat& bgr, std::string& error) = 0;
  virtual bool rewind() = 0; // files: back to the first frame
  virtual cv::Size size() const = 0;
  virtual double fps() const = 0; // 0: the stream does not say
  virtual void close() = 0;
  // CPU time the conversions to BGR have taken since open (0: not counted).
  virtual int64_t convert_cpu_ns() const { return 0; }
};

// Files and RTSP: FFmpeg's libraries, one decoder thread (ffmpeg_video.h).
class FfmpegReader final : public VideoReader {
public:
  FfmpegReader(const SourceParams& p, SourceKind kind) {
    options_.uri = p.uri;
    options_.network = kind == SourceKind::Rtsp;
    options_.rtsp_transport = p.rtsp_transport;
    options_.open_timeout_s = p.open_timeout_s;
    options_.read_timeout_s = p.read_timeout_s;
  }
  bool open(std::string& error) override {
    if (!options_.network) {
      // The system's own reason: a link that loops, a folder that may
      // not be entered, as well as a name that is not there.
      std::error_code ec;
      if (!fs::exists(options_.uri, ec)) {
        error = ec ? "cannot open " + options_.uri + ": " + ec.message()
                   : "no such file: " + options_.uri;
        return false;
      }
    }
    if (video_.open(options_, error))
      return true;
    error = kind_name() + " source: " + error;
    return false;
  }
  VideoRead read(cv::Mat& bgr, std::string& error) override {
    const VideoRead r = video_.read(bgr, error);
    if (r == VideoRead::Error)
      error = kind_name() + " source " + error;
    return r;
  }
  bool rewind() override { return video_.rewind(); }
  cv::Size size() const override { return video_.size(); }
  double fps() const override { return video_.fps(); }
  void close() override { video_.close(); }
  int64_t convert_cpu_ns() const override { return video_.convert_cpu_ns(); }

private:
  std::string kind_name() const { return options_.network ? "rtsp" : "file"; }

  FfmpegVideoOptions options_;
  FfmpegVideo video_;
};

// V4L2 cameras: OpenCV's capture.
class V4l2Reader final : public VideoReader {
public:
  explicit V4l2Reader(const SourceParams& p) : p_(p) {}
  bool open(std::string& error) override {
    cap_.open(p_.uri, cv::CAP_V4L2,
              {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, int(p_.open_timeout_s * 1000),
               cv::CAP_PROP_READ_TIMEOUT_MSEC, int(p_.read_timeout_s * 1000)});
    if (!cap_.isOpened()) {
      error = "cannot open v4l2 source " + p_.uri;
      return false;
    }
    return true;
  }
  VideoRead read(cv::Mat& bgr, std::string& error) override {
    if (cap_.read(bgr) && !bgr.empty())
      return VideoRead::Frame;
    error = "v4l2 source " + p_.uri + ": read failed (camera lost)";
    return VideoRead::Error;
  }
  bool rewind() override { return false; }
  cv::Size size() const override {
    return {int(cap_.get(cv::CAP_PROP_FRAME_WIDTH)), int(cap_.get(cv::CAP_PROP_FRAME_HEIGHT))};
  }
  double fps() const override { return cap_.get(cv::CAP_PROP_FPS); }
  void close() override {
    if (cap_.isOpened())
      cap_.release();
  }

private:
  SourceParams p_;
  cv::VideoCapture cap_;
};

// Video files, RTSP and V4L2 cameras: frame numbers, media time, pacing
// and looping over a VideoReader.
class VideoSource final : public FrameSource {
public:
  VideoSource(const SourceParams& p, SourceKind kind) : p_(p), kind_(kind) {
    if (kind == SourceKind::V4l2)
      reader_ = std::make_unique<V4l2Reader>(p);
    else
      reader_ = std::make_unique<FfmpegReader>(p, kind);
  }

  bool open(std::string& error) override {
    close();
    if (!reader_->open(error))
      return false;
    info_.size = reader_->size();
    const double fps = reader_->fps();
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
    read_start_cpu_ns_ = thread_cpu_ns();
    convert_start_cpu_ns_ = reader_->convert_cpu_ns();
    const VideoRead r = reader_->read(out.bgr, error);
    if (r == VideoRead::Frame)
      return finish(out);
    // A file that cannot go on (its frame size changed) fails with the
    // reason; only its end is an end.
    if (kind_ != SourceKind::File || r == VideoRead::Error)
      return ReadStatus::Error;
    if (r == VideoRead::End && p_.loop && number_ > 0 && reader_->rewind()) {
      // Start the file again; media time goes on from where it was.
      loop_offset_s_ += double(number_ - loop_start_) / info_.fps;
      loop_start_ = number_;
      if (reader_->read(out.bgr, error) == VideoRead::Frame)
        return finish(out);
    }
    return ReadStatus::End;
  }

  void close() override { reader_->close(); }

private:
  ReadStatus finish(CapturedFrame& out) {
    out.capture_ns = steady_now_ns();
    out.decode_ns = out.capture_ns - read_start_ns_;
    out.read_cpu_ns = thread_cpu_ns() - read_start_cpu_ns_;
    out.convert_cpu_ns = std::max<int64_t>(0, reader_->convert_cpu_ns() - convert_start_cpu_ns_);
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
  std::unique_ptr<VideoReader> reader_;
  SourceInfo info_;
  int64_t number_ = 0, first_ns_ = -1, loop_start_ = 0, read_start_ns_ = 0;
  int64_t read_start_cpu_ns_ = 0, convert_start_cpu_ns_ = 0;
  double loop_offset_s_ = 0;
  Pacer pacer_;
};

// A folder of images (jpg, png, bmp...), in file-name order. An image that
// does not decode, whose header claims more than kMaxSide pixels on a side
// (refused before the decoder allocates them), or whose size is not the
// first image's (the tracks' geometry is the first's) is skipped and
// reported, with its reason; the sequence goes on.
class FolderSource final : public FrameSource {
public:
  static constexpr size_t kProbeImages = 16;
  static constexpr int kMaxSide = 8192; // as a video file's frames (FfmpegOptions::max_side)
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
    std::string why;
    for (size_t i = 0; i < std::min(files_.size(), kProbeImages) && first.empty(); ++i)
      first = decode(files_[i], why);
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
    std::string why;
    out.bgr = decode(file, why);
    const int64_t number = number_++;
    if (out.bgr.empty()) {
      error = why + " (skipped)";
      return ReadStatus::Skipped;
    }
    if (out.bgr.size() != info_.size) {
      error = file + " is " + std::to_string(out.bgr.cols) + "x" + std::to_string(out.bgr.rows) +
              ", not the stream's " + std::to_string(info_.size.width) + "x" +
              std::to_string(info_.size.height) + " (skipped)";
      out.bgr.release();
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
  // The image, or an empty Mat with `why` set: an oversized header, a
  // decoder that fails or throws (its allocation, say).
  static cv::Mat decode(const std::string& file, std::string& why) {
    if (const auto declared = live::image_file_header_size(file);
        declared && (declared->width > kMaxSide || declared->height > kMaxSide)) {
      why = file + " declares " + std::to_string(declared->width) + "x" +
            std::to_string(declared->height) + ", more than " + std::to_string(kMaxSide) +
            " on a side";
      return {};
    }
    cv::Mat img;
    try {
      img = cv::imread(file, cv::IMREAD_COLOR);
    } catch (const cv::Exception& e) {
      why = "cannot decode " + file + ": " + e.what();
      return {};
    }
    if (img.empty())
      why = "cannot decode " + file;
    return img;
  }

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
    return std::make_unique<VideoSource>(params, kind);
  }
}

} // namespace motiontrack
