#include "pipeline/live/sources/ffmpeg_video.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include <opencv2/core.hpp>

#include "pipeline/common/buffer_pool.h"
#include "pipeline/live/sources/frame_source.h" // steady_now_ns, thread_cpu_ns

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/display.h>
#include <libavutil/error.h>
#include <libavutil/log.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

namespace motiontrack {

namespace {

std::string av_error(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, text, sizeof text);
  return text;
}

// Bytes past a frame's last row that swscale may write (see convert_frame);
// the capture's buffers have as many to spare.
constexpr size_t kSlack = BufferPool::kSlack;

// Read attempts a file's demuxer may answer "not yet" before it is ended.
constexpr int kMaxWaits = 1000;

std::string seconds_text(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", s);
  return text;
}

// A run of this many video packets that give the decoder nothing it can
// use (each refused as invalid data) is a stream that does not decode.
constexpr int kMaxRefusedPackets = 100;

} // namespace

struct FfmpegVideo::State {
  FfmpegVideoOptions options;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* frame = nullptr;
  SwsContext* convert = nullptr;
  int stream = -1;
  cv::Size decoded; // the coded picture's size, before rotation
  int rotation = 0; // clockwise degrees: 0, 90, 180 or 270
  double fps = 0;
  int64_t packets = 0, frames = 0, convert_cpu_ns = 0;
  bool draining = false; // the demuxer is at its end; the decoder gives out what it holds
  cv::Mat rotated;       // the frame before rotation, when there is one
  cv::Mat aligned;       // the frame when the output cannot take it in place
  // The network's deadline (steady ns, 0: none), read by FFmpeg's blocking
  // calls through interrupt_callback.
  int64_t deadline_ns = 0;

  static int interrupt(void* self) { return static_cast<const State*>(self)->timed_out() ? 1 : 0; }
  void arm(double seconds) {
    deadline_ns = options.network ? steady_now_ns() + int64_t(seconds * 1e9) : 0;
  }
  bool timed_out() const { return deadline_ns != 0 && steady_now_ns() > deadline_ns; }

  void release() {
    sws_freeContext(convert);
    convert = nullptr;
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
    stream = -1;
    draining = false;
    packets = frames = convert_cpu_ns = 0;
  }

  // The display matrix's rotation, as OpenCV 4.6 reads and applies it (its
  // default CAP_PROP_ORIENTATION_AUTO): the matrix's angle, taken as
  // clockwise degrees (tested against OpenCV on clips of all three turns).
  void read_rotation() {
    rotation = 0;
    const uint8_t* matrix =
        av_stream_get_side_data(format->streams[stream], AV_PKT_DATA_DISPLAYMATRIX, nullptr);
    if (matrix == nullptr)
      return;
    int degrees =
        int(std::lround(av_display_rotation_get(reinterpret_cast<const int32_t*>(matrix))));
    degrees = ((degrees % 360) + 360) % 360;
    rotation = degrees == 90 || degrees == 180 || degrees == 270 ? degrees : 0;
  }

  // The decoded frame into `bgr`, converted and rotated; false (with
  // `error`) when its size is not the stream's.
  bool convert_frame(cv::Mat& bgr, std::string& error) {
    const cv::Size size(frame->width, frame->height);
    if (size != decoded) {
      error = options.uri + ": the frame size changed from " + std::to_string(decoded.width) + "x" +
              std::to_string(decoded.height) + " to " + std::to_string(size.width) + "x" +
              std::to_string(size.height);
      return false;
    }
    convert = sws_getCachedContext(convert, size.width, size.height, AVPixelFormat(frame->format),
                                   size.width, size.height, AV_PIX_FMT_BGR24, SWS_BICUBIC, nullptr,
                                   nullptr, nullptr);
    if (convert == nullptr) {
      const char* name = av_get_pix_fmt_name(AVPixelFormat(frame->format));
      error = options.uri + ": cannot convert its pixel format " + (name ? name : "?") + " to BGR";
      return false;
    }
    cv::Mat& target = rotation != 0 ? rotated : bgr;
    if (target.size() != size || target.type() != CV_8UC3)
      target = BufferPool::with_slack(size, CV_8UC3); // so that swscale writes it in place
    // swscale's SIMD converters want 16-byte rows, and write up to a vector
    // past a row's end (a 362 px frame overran its buffer by 16 bytes). So
    // a frame is converted in place only into rows of 16-byte multiples
    // with kSlack bytes to spare after the last; otherwise into a buffer of
    // ours, then copied.
    // (A view's dataend is its parent's: the end is counted here.)
    const uchar* end = target.data + target.total() * target.elemSize();
    const bool in_place =
        target.step % 16 == 0 && target.isContinuous() && size_t(target.datalimit - end) >= kSlack;
    cv::Mat out = target;
    if (!in_place) {
      const int step = (size.width * 3 + 15) / 16 * 16;
      const int rows = size.height + 1 + int(kSlack) / step;
      if (aligned.rows != rows || aligned.cols != step)
        aligned.create(rows, step, CV_8UC1);
      out = cv::Mat(size, CV_8UC3, aligned.data, size_t(step));
    }
    uint8_t* planes[4] = {out.data, nullptr, nullptr, nullptr};
    int strides[4] = {int(out.step), 0, 0, 0};
    sws_scale(convert, frame->data, frame->linesize, 0, size.height, planes, strides);
    if (!in_place)
      out.copyTo(target);
    if (rotation == 90)
      cv::rotate(rotated, bgr, cv::ROTATE_90_CLOCKWISE);
    else if (rotation == 180)
      cv::rotate(rotated, bgr, cv::ROTATE_180);
    else if (rotation == 270)
      cv::rotate(rotated, bgr, cv::ROTATE_90_COUNTERCLOCKWISE);
    return true;
  }
};

FfmpegVideo::FfmpegVideo() : s_(std::make_unique<State>()) {}
FfmpegVideo::~FfmpegVideo() {
  s_->release();
}

bool FfmpegVideo::open(const FfmpegVideoOptions& options, std::string& error) {
  // FFmpeg prints a line, without the stream's name, for every damaged
  // packet; our errors carry the uri and FFmpeg's reason and are reported
  // once by the caller. Unless someone chose a level, only fatal ones print.
  static std::once_flag quiet;
  std::call_once(quiet, [] {
    if (av_log_get_level() == AV_LOG_INFO)
      av_log_set_level(AV_LOG_FATAL);
    avformat_network_init(); // once, before any thread opens a network stream
  });
  close();
  State& s = *s_;
  s.options = options;
  const auto fail = [&](const std::string& what, int code) {
    error =
        "cannot open " + options.uri + ": " + what + (code != 0 ? " (" + av_error(code) + ")" : "");
    s.release();
    return false;
  };
  if (!options.network) {
    // open() of a FIFO nobody writes (or a socket, a device) blocks in the
    // kernel, beyond the reach of FFmpeg's interrupt callback and of the
    // deadline: a file source opens regular files only.
    std::error_code ec;
    const auto st = std::filesystem::status(options.uri, ec);
    if (!ec && st.type() != std::filesystem::file_type::regular)
      return fail("not a regular file (a FIFO, a socket or a device is refused)", 0);
  }
  s.format = avformat_alloc_context();
  if (s.format == nullptr)
    return fail("out of memory", 0);
  s.format->interrupt_callback = {&State::interrupt, &s};
  AVDictionary* demuxer_options = nullptr;
  if (options.network)
    av_dict_set(&demuxer_options, "rtsp_transport", options.rtsp_transport.c_str(), 0);
  // What a source may open beyond its own uri: a file only files (not the
  // network a playlist or a concat list could name), RTSP only what RTSP
  // runs over.
  av_dict_set(&demuxer_options, "protocol_whitelist",
              options.network ? "tcp,udp,rtp,srtp,tls,http,https,crypto" : "file", 0);
  s.arm(options.open_timeout_s);
  int r = avformat_open_input(&s.format, options.uri.c_str(), nullptr, &demuxer_options);
  av_dict_free(&demuxer_options);
  if (r < 0) { // avformat_open_input frees the context on failure
    s.format = nullptr;
    // Timed out, FFmpeg's code is only how the wait was broken off
    // (EPERM or "exit requested"), not a reason: it is left out.
    return fail(s.timed_out() ? "timed out" : "no readable video", s.timed_out() ? 0 : r);
  }
  if ((r = avformat_find_stream_info(s.format, nullptr)) < 0)
    return fail(s.timed_out() ? "timed out probing its streams" : "cannot probe its streams",
                s.timed_out() ? 0 : r);
  const AVCodec* decoder = nullptr;
  s.stream = av_find_best_stream(s.format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
  if (s.stream < 0 || decoder == nullptr)
    return fail(s.stream == AVERROR_DECODER_NOT_FOUND ? "no decoder for its video"
                                                      : "it has no video stream",
                0);
  AVStream* st = s.format->streams[s.stream];
  s.codec = avcodec_alloc_context3(decoder);
  if (s.codec == nullptr || avcodec_parameters_to_context(s.codec, st->codecpar) < 0)
    return fail("cannot set up its decoder", 0);
  s.codec->thread_count = 1; // see the header: no frames held back, no threads
  if ((r = avcodec_open2(s.codec, decoder, nullptr)) < 0)
    return fail(std::string("cannot open its ") + decoder->name + " decoder", r);
  s.decoded = {s.codec->width, s.codec->height};
  if (s.decoded.width <= 0 || s.decoded.height <= 0)
    return fail("its video has no frame size", 0);
  if (s.decoded.width > options.max_side || s.decoded.height > options.max_side)
    return fail("its frames are " + std::to_string(s.decoded.width) + "x" +
                    std::to_string(s.decoded.height) + ", more than " +
                    std::to_string(options.max_side) + " on a side",
                0);
  const AVRational rate = av_guess_frame_rate(s.format, st, nullptr);
  s.fps = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0;
  s.read_rotation();
  s.packet = av_packet_alloc();
  s.frame = av_frame_alloc();
  if (s.packet == nullptr || s.frame == nullptr)
    return fail("out of memory", 0);
  s.deadline_ns = 0;
  return true;
}

bool FfmpegVideo::is_open() const {
  return s_->codec != nullptr;
}

void FfmpegVideo::close() {
  s_->release();
}

VideoRead FfmpegVideo::read(cv::Mat& bgr, std::string& error) {
  State& s = *s_;
  if (s.codec == nullptr) {
    error = "read before open";
    return VideoRead::Error;
  }
  const bool file = !s.options.network;
  // A file's damage ends it (OpenCV's reader ends there too); a network
  // stream's is a loss, and the stream is opened again.
  const auto damaged = [&](const std::string& what) {
    error = s.options.uri + ": " + what;
    return file ? VideoRead::End : VideoRead::Error;
  };
  s.arm(s.options.read_timeout_s); // the whole read, whatever else the stream carries
  int refused = 0, waits = 0;
  for (;;) {
    int r = avcodec_receive_frame(s.codec, s.frame);
    if (r == 0) {
      const int64_t cpu0 = thread_cpu_ns();
      const bool ok = s.convert_frame(bgr, error);
      s.convert_cpu_ns += thread_cpu_ns() - cpu0;
      av_frame_unref(s.frame);
      if (!ok)
        return VideoRead::Error;
      ++s.frames;
      s.deadline_ns = 0;
      return VideoRead::Frame;
    }
    if (r == AVERROR_EOF)
      return file ? VideoRead::End : damaged("the stream ended");
    if (r != AVERROR(EAGAIN))
      return damaged("decoding failed (" + av_error(r) + ")");
    if (s.draining) // nothing more will come
      return file ? VideoRead::End : damaged("the stream ended");
    r = av_read_frame(s.format, s.packet);
    // No data yet: wait while the deadline (network) or a bound (files,
    // where it should not happen) allows.
    if (r == AVERROR(EAGAIN) && !s.timed_out() && (!file || ++waits <= kMaxWaits)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    if (r < 0) {
      if (s.timed_out())
        return damaged("no frame for " + seconds_text(s.options.read_timeout_s) + " s");
      if (r != AVERROR_EOF && !file)
        return damaged("read failed (" + av_error(r) + ")");
      // The end of the data (or damage in a file): what the decoder holds
      // comes out first.
      s.draining = true;
      avcodec_send_packet(s.codec, nullptr);
      continue;
    }
    if (s.packet->stream_index != s.stream) {
      av_packet_unref(s.packet);
      continue;
    }
    r = avcodec_send_packet(s.codec, s.packet);
    av_packet_unref(s.packet);
    ++s.packets;
    // One thread, frames taken out before each packet: the decoder never
    // answers EAGAIN here. A packet it refuses is skipped, a long run of
    // them ends the stream.
    if (r < 0 && ++refused >= kMaxRefusedPackets)
      return damaged(std::to_string(refused) + " packets in a row do not decode (" + av_error(r) +
                     ")");
  }
}

bool FfmpegVideo::rewind() {
  State& s = *s_;
  if (s.codec == nullptr || s.options.network)
    return false;
  if (av_seek_frame(s.format, s.stream,
                    s.format->streams[s.stream]->start_time == AV_NOPTS_VALUE
                        ? 0
                        : s.format->streams[s.stream]->start_time,
                    AVSEEK_FLAG_BACKWARD) < 0)
    return false;
  avcodec_flush_buffers(s.codec);
  s.draining = false;
  return true;
}

cv::Size FfmpegVideo::size() const {
  return s_->rotation == 90 || s_->rotation == 270 ? cv::Size(s_->decoded.height, s_->decoded.width)
                                                   : s_->decoded;
}
double FfmpegVideo::fps() const {
  return s_->fps;
}
int64_t FfmpegVideo::packets() const {
  return s_->packets;
}
int64_t FfmpegVideo::frames() const {
  return s_->frames;
}
int64_t FfmpegVideo::convert_cpu_ns() const {
  return s_->convert_cpu_ns;
}

} // namespace motiontrack
