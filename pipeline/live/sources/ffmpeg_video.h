// A video file or RTSP stream read by FFmpeg's own libraries (libavformat,
// libavcodec, libswscale), one frame per read, as BGR.
//
// Why not cv::VideoCapture, which wraps the same libraries: OpenCV 4.6
// decodes with as many frame threads as the machine has cores, and offers
// no way to change that (CAP_PROP_N_THREADS came in 4.7). A frame-threaded
// H.264 decoder holds back threads − 1 frames before it gives the first
// one out: on a live camera every frame then waits for the packets of the
// next ones (40 ms on this 2-core machine at 25 fps, 600 ms on 16 cores),
// and capture-to-publish cannot see that wait, because a frame is
// "captured" when the decoder hands it over. The threads also cost CPU: on
// this machine one thread decodes the benchmark's clip with less CPU than
// two. The pipeline already runs its streams in parallel, so each decoder
// uses one thread, and hands a frame out as soon as its packet is in.
//
// The pixels are OpenCV's: the same decoder and the same swscale
// conversion to BGR24 (bicubic flags, as OpenCV 4.6 passes), and the
// display matrix's rotation applied as OpenCV applies it by default.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace motiontrack {

struct FfmpegVideoOptions {
  std::string uri;            // a file path or rtsp:// URL
  bool network = false;       // RTSP: the timeouts apply and the transport is set
  std::string rtsp_transport; // tcp | udp (network only)
  double open_timeout_s = 5;  // network: opening and probing together
  double read_timeout_s = 3;  // network: no frame for this long is a loss
  int max_side = 8192;        // a larger frame is refused at open (memory bound)
};

enum class VideoRead { Frame, End, Error };

class FfmpegVideo {
public:
  FfmpegVideo();
  ~FfmpegVideo();
  FfmpegVideo(const FfmpegVideo&) = delete;
  FfmpegVideo& operator=(const FfmpegVideo&) = delete;

  // false with `error` naming the uri and FFmpeg's reason.
  bool open(const FfmpegVideoOptions& options, std::string& error);
  bool is_open() const;
  void close();

  // The next frame into `bgr` (its buffer is used again when it already has
  // the size). End: a file has no more frames; Error: a stream is lost, a
  // read timed out, or the frame size changed (`error` says which). A file
  // whose data ends in garbage ends there: End, as OpenCV's reader does.
  VideoRead read(cv::Mat& bgr, std::string& error);
  // Back to the first frame (files): false when the file cannot seek.
  bool rewind();

  cv::Size size() const;   // as read() gives it (after rotation)
  double fps() const;      // the stream's frame rate, 0 when it does not say
  int64_t packets() const; // video packets given to the decoder since open
  int64_t frames() const;  // frames handed out since open
  // CPU time of the conversions to BGR since open (the reading thread's).
  int64_t convert_cpu_ns() const;

private:
  struct State;
  std::unique_ptr<State> s_;
};

} // namespace motiontrack
