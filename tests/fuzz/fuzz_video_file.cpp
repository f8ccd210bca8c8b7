// libFuzzer target: a video file read by FfmpegVideo (files and RTSP,
// pipeline/live/sources/ffmpeg_video.h). FFmpeg's demuxers and decoders are fuzzed
// upstream; this drives our side of them on any bytes: open (probe, the
// frame-size bound), reading to the end or to the first error, and a
// rewind. Nothing may crash, hang or grow without bound.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include <opencv2/core.hpp>

#include "pipeline/live/sources/ffmpeg_video.h"
#include "tests/fuzz/scratch_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const motiontrack::fuzz::ScratchFile file("motiontrack-fuzz-video", "");
  if (!file.write(data, size))
    return 0;
  motiontrack::FfmpegVideoOptions o;
  o.uri = file.path();
  o.max_side = 1024; // keeps a hostile header's frame size within the fuzzer's memory
  motiontrack::FfmpegVideo video;
  std::string error;
  if (!video.open(o, error))
    return 0;
  cv::Mat frame;
  for (int i = 0; i < 16 && video.read(frame, error) == motiontrack::VideoRead::Frame; ++i)
    if (frame.size() != video.size())
      __builtin_trap(); // a frame of another size than the one announced
  if (video.rewind())
    (void)video.read(frame, error);
  return 0;
}
