// Frame sources: where a stream's frames come from. One interface over V4L2
// cameras, RTSP, video files, image-sequence folders and the built-in
// synthetic scene; create() picks the implementation from the config.
//
// A source is used by one thread at a time: its stream's capture thread,
// which also opens it again after a failure (see stream_capture.h).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "pipeline/scene/synthetic_scene.h"

namespace motiontrack {

enum class SourceKind { Auto, File, Rtsp, V4l2, Folder, Synthetic };
const char* to_string(SourceKind k);
SourceKind source_kind_from_string(const std::string& s); // throws std::invalid_argument

struct SourceParams {
  std::string uri;                    // path, rtsp://..., /dev/videoN, or "synthetic"
  SourceKind kind = SourceKind::Auto; // Auto: from the uri
  std::string rtsp_transport = "tcp"; // tcp | udp
  double fps = 0;            // folders and synthetic: the frame rate (0: 25); others: override
  bool realtime = false;     // files, folders: pace reads at fps (then live-like: drops)
  bool loop = false;         // files, folders, synthetic: start again at the end
  double open_timeout_s = 5; // RTSP/V4L2: give up opening after this long
  double read_timeout_s = 3; // RTSP/V4L2: a read stalled this long is a loss
  SyntheticSceneParams synthetic;
};

// The kind a uri implies (rtsp:// → Rtsp, /dev/video → V4l2, a folder →
// Folder, "synthetic" → Synthetic, anything else → File).
SourceKind resolve_kind(const SourceParams& p);

struct SourceInfo {
  cv::Size size;
  double fps = 25;
  bool live = false; // frames arrive on their own clock: never block the capture
};

struct CapturedFrame {
  cv::Mat bgr;
  int64_t capture_ns = 0; // steady clock, when the frame was read
  double media_s = 0;     // the frame's time in the stream (s), for the motion model
  int64_t number = 0;     // frame number within the source (from 0)
  int64_t decode_ns = 0;  // time the read (demux and decode) took
  // CPU time of the reading thread for this frame: the whole read (demux,
  // decode, conversion to BGR; waiting costs none) and the conversion alone.
  int64_t read_cpu_ns = 0, convert_cpu_ns = 0;
};

// Skipped: this frame could not be decoded but the source goes on (a
// corrupt image in a folder); Error: the source is lost (reconnect).
enum class ReadStatus { Ok, Skipped, End, Error };

class FrameSource {
public:
  virtual ~FrameSource() = default;
  // false with `error` set when the source cannot be opened.
  virtual bool open(std::string& error) = 0;
  virtual SourceInfo info() const = 0;
  // Blocks until the next frame (or the pacing time for realtime files).
  virtual ReadStatus read(CapturedFrame& out, std::string& error) = 0;
  virtual void close() = 0;

  static std::unique_ptr<FrameSource> create(const SourceParams& params);
};

int64_t steady_now_ns();
// CPU time the calling thread has used.
int64_t thread_cpu_ns();

} // namespace motiontrack
