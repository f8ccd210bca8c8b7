// motiontrack-bench: the live pipeline's throughput, drops and latency on
// this machine. Not a test: it prints and writes what it
// measured, and says whether each target was met.
//
// Input: a real 640×480 clip (the MOT pedestrian sequence tud_stadtmitte_a,
// 7 people in its first frame), encoded here to H.264 in an .mp4 so that
// every stream decodes real video, played as N streams paced in real time
// at 25 fps (looped), each tracking M of the people.
//
// 1. The detector-bound limit, measured first in the same run: one NanoTrack
//    detection on one thread takes d ms (median), so the machine can do at
//    most cores × 1000 / d target-frames per second. Reported beside it, not
//    judged: the same with every core detecting at once, the limit the
//    machine's own scaling leaves.
// 2. Saturation: an N×M offered well above that limit; the sustained
//    target-frames per second must reach ≥ 85 % of it.
// 3. 70 % load: N×M chosen to offer 70 % of the limit; zero drops and p99
//    capture-to-publish latency ≤ 2 × p50.
// 4. The largest N×M that runs in real time (every stream at ≥ 99 % of
//    25 fps with no drops).
// --max-targets above 7 tracks people more than once (each a target of its
// own, the same work): a fast detector needs more targets per stream than
// the clip has people to reach its limit.
// The streams' frames are evenly spread over a frame period (--phases
// spread, the default), as independent cameras' would be; --phases open
// leaves them where the streams' opening times put them.
//
// --camera 480p|720p|1080p plays camera-like H.264 instead: the same clip
// scaled to that size and encoded here by x264 (through GStreamer) as a
// camera encodes, no B-frames, a key frame every 2 s, a constant 1, 2 or
// 4 Mbit/s, 60 s long; --rtsp serves it from 127.0.0.1 over RTSP
// (scripts/rtsp_server.py, without encoding it again), one session per
// stream, as the server would read cameras. --curve M1,M2,... then finds,
// for each number M of targets a stream, the most streams in real time.
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <spdlog/spdlog.h>

#include "pipeline/common/data_paths.h"
#include "pipeline/eval/plot.h"
#include "pipeline/eval/sequence.h"
#include "pipeline/live/live_pipeline.h"
#include "pipeline/live/sources/ffmpeg_video.h"
#include "pipeline/live/sources/frame_source.h"
#include "tools/rtsp_server_process.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
}

namespace mt = motiontrack;
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double quantile(std::vector<double> v, double q) {
  if (v.empty())
    return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const size_t i = size_t(pos);
  const double f = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

// Every capture-to-publish latency, exactly (not the histogram's buckets),
// from the moment `armed` is set (after the warm-up), with when and where
// each frame was captured, so that the slowest can be told apart: one
// stream's or all of them at once, in step with the clip's loop or not.
struct LatencySample {
  int64_t capture_ns = 0;
  double ms = 0;
  std::string stream;
  int64_t sequence = 0; // the frame's number in the looped clip
};

class LatencySink final : public mt::TrackSink {
public:
  void on_frame(const mt::FrameTracks& f) override {
    if (!armed.load(std::memory_order_relaxed))
      return;
    std::lock_guard lock(mu_);
    samples_.push_back(
        {f.capture_ns, double(f.publish_ns - f.capture_ns) * 1e-6, f.stream_id, f.sequence});
    target_frames_ += f.tracks.size();
    frames_[f.stream_id]++;
  }
  std::vector<LatencySample> samples() {
    std::lock_guard lock(mu_);
    return samples_;
  }
  uint64_t target_frames() {
    std::lock_guard lock(mu_);
    return target_frames_;
  }
  std::map<std::string, uint64_t> frames() {
    std::lock_guard lock(mu_);
    return frames_;
  }
  std::atomic<bool> armed{false};

private:
  std::mutex mu_;
  std::vector<LatencySample> samples_;
  uint64_t target_frames_ = 0;
  std::map<std::string, uint64_t> frames_;
};

struct Clip {
  std::string file;
  std::vector<mt::Box> people; // the boxes in the first frame
};

Clip make_clip(const std::string& data, const std::string& work) {
  const auto seq =
      mt::eval::load_sequence((fs::path(data) / "multi" / "tud_stadtmitte_a").string());
  Clip c;
  c.file = (fs::path(work) / "tud_stadtmitte_a.mp4").string();
  if (!fs::exists(c.file)) {
    const std::string tmp = c.file + ".part.mp4";
    cv::VideoWriter w(tmp, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), 25,
                      seq.frame_size);
    if (!w.isOpened())
      throw std::runtime_error("cannot write H.264 to " + tmp + " (FFmpeg without libx264?)");
    for (size_t i = 0; i < seq.frames.size(); ++i)
      w.write(seq.load_frame(i));
    w.release();
    fs::rename(tmp, c.file);
  }
  for (const auto& [id, boxes] : seq.truth)
    if (!boxes.empty() && boxes[0])
      c.people.push_back(*boxes[0]);
  return c;
}

struct CameraFormat {
  std::string name;
  int width = 0, height = 0, kbits = 0;
};

CameraFormat camera_format(const std::string& name) {
  if (name == "480p")
    return {name, 640, 480, 1000};
  if (name == "720p")
    return {name, 1280, 720, 2000};
  if (name == "1080p")
    return {name, 1920, 1080, 4000};
  throw std::runtime_error("--camera: '" + name + "' is not 480p, 720p or 1080p");
}

// Runs a program to its end; throws naming it when it cannot run or fails.
void run_program(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (auto& a : args)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0)
    throw std::runtime_error("cannot run " + args[0] + " (scripts/install-deps.sh installs it)");
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error(args[0] + " failed making the camera clip");
}

// The crowd clip as a camera would send it (see the top of this file),
// made once into the work folder; its people scaled to the new size.
Clip make_camera_clip(const std::string& data, const std::string& work, const CameraFormat& f) {
  const fs::path frames = fs::path(data) / "multi" / "tud_stadtmitte_a";
  const auto seq = mt::eval::load_sequence(frames.string());
  Clip c;
  c.file = (fs::path(work) / ("camera-" + f.name + ".mp4")).string();
  if (!fs::exists(c.file)) {
    const std::string tmp = c.file + ".part.mp4";
    spdlog::info("encoding {} ({}x{}, {} kbit/s, 60 s): about a minute", c.file, f.width, f.height,
                 f.kbits);
    run_program({"gst-launch-1.0",
                 "-q",
                 "multifilesrc",
                 "location=" + (frames / "%08d.png").string(),
                 "index=1",
                 "loop=true",
                 "num-buffers=1500",
                 "caps=image/png,framerate=25/1",
                 "!",
                 "pngdec",
                 "!",
                 "videoconvert",
                 "!",
                 "videoscale",
                 "!",
                 "video/x-raw,format=I420,width=" + std::to_string(f.width) +
                     ",height=" + std::to_string(f.height),
                 "!",
                 "x264enc",
                 "tune=zerolatency",
                 "speed-preset=veryfast",
                 "key-int-max=50",
                 "bitrate=" + std::to_string(f.kbits),
                 "!",
                 "h264parse",
                 "!",
                 "mp4mux",
                 "!",
                 "filesink",
                 "location=" + tmp});
    fs::rename(tmp, c.file);
  }
  const double sx = double(f.width) / seq.frame_size.width,
               sy = double(f.height) / seq.frame_size.height;
  for (const auto& [id, boxes] : seq.truth)
    if (!boxes.empty() && boxes[0])
      c.people.push_back({boxes[0]->x * sx, boxes[0]->y * sy, boxes[0]->w * sx, boxes[0]->h * sy});
  return c;
}

// What `ffmpeg -threads 1 -i FILE -f null -` costs, without the ffmpeg
// program (Debian's is not installed here): libavformat and libavcodec
// alone, one decoder thread, frames dropped as they come out. The calling
// thread's CPU milliseconds per frame over the first `limit` frames.
double reference_decode_ms(const std::string& file, int limit) {
  AVFormatContext* format = nullptr;
  if (avformat_open_input(&format, file.c_str(), nullptr, nullptr) < 0 ||
      avformat_find_stream_info(format, nullptr) < 0)
    throw std::runtime_error("cannot open " + file);
  const int stream = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  const AVCodec* codec = avcodec_find_decoder(format->streams[stream]->codecpar->codec_id);
  AVCodecContext* ctx = avcodec_alloc_context3(codec);
  avcodec_parameters_to_context(ctx, format->streams[stream]->codecpar);
  ctx->thread_count = 1;
  avcodec_open2(ctx, codec, nullptr);
  AVPacket* packet = av_packet_alloc();
  AVFrame* frame = av_frame_alloc();
  int frames = 0;
  const int64_t cpu0 = mt::thread_cpu_ns();
  while (frames < limit && av_read_frame(format, packet) >= 0) {
    if (packet->stream_index == stream && avcodec_send_packet(ctx, packet) >= 0)
      while (avcodec_receive_frame(ctx, frame) == 0)
        ++frames;
    av_packet_unref(packet);
  }
  const double ms = 1e-6 * double(mt::thread_cpu_ns() - cpu0) / std::max(1, frames);
  av_frame_free(&frame);
  av_packet_free(&packet);
  avcodec_free_context(&ctx);
  avformat_close_input(&format);
  return ms;
}

// The server's own reader on the same file: CPU ms per frame of the whole
// read (demux, decode, conversion to BGR) and of the conversion alone.
std::pair<double, double> server_decode_ms(const std::string& file, int limit) {
  mt::FfmpegVideo video;
  mt::FfmpegVideoOptions o;
  o.uri = file;
  std::string error;
  if (!video.open(o, error))
    throw std::runtime_error(error);
  cv::Mat bgr;
  int frames = 0;
  const int64_t cpu0 = mt::thread_cpu_ns();
  while (frames < limit && video.read(bgr, error) == mt::VideoRead::Frame)
    ++frames;
  const double n = std::max(1, frames);
  return {1e-6 * double(mt::thread_cpu_ns() - cpu0) / n, 1e-6 * double(video.convert_cpu_ns()) / n};
}

// Both, alternated 5 times; the medians and their ratio.
json decode_comparison(const std::string& file) {
  constexpr int kFrames = 500;
  std::vector<double> reference, ours, conversion;
  for (int i = 0; i < 5; ++i) {
    reference.push_back(reference_decode_ms(file, kFrames));
    const auto [read, convert] = server_decode_ms(file, kFrames);
    ours.push_back(read);
    conversion.push_back(convert);
  }
  const double ref = quantile(reference, 0.5), read = quantile(ours, 0.5),
               convert = quantile(conversion, 0.5);
  spdlog::info("decoding {} ({} frames, one thread, CPU a frame): libavcodec alone {:.2f} ms; "
               "the server's reader {:.2f} ms ({:.2f} ×), of which the conversion to BGR "
               "{:.2f} ms, decoding alone {:.2f} ms ({:.2f} ×)",
               file, kFrames, ref, read, read / ref, convert, read - convert,
               (read - convert) / ref);
  return {{"file", file},
          {"frames", kFrames},
          {"reference_ms", ref},
          {"reader_ms", read},
          {"reader_conversion_ms", convert},
          {"ratio", read / ref},
          {"ratio_without_conversion", (read - convert) / ref},
          {"reference_runs_ms", reference},
          {"reader_runs_ms", ours}};
}

// scripts/rtsp_server.py serving one file, each session from its start.
std::unique_ptr<motiontrack::tools::RtspServerProcess> serve_over_rtsp(const std::string& file) {
  auto server = std::make_unique<motiontrack::tools::RtspServerProcess>(
      std::string(MOTIONTRACK_SOURCE_DIR) + "/scripts/rtsp_server.py",
      std::vector<std::string>{"--file", file}, motiontrack::tools::free_port());
  const std::string error = server->start();
  if (!error.empty())
    throw std::runtime_error(error);
  return server;
}

// One NanoTrack detection's time on one thread, measured again around
// every run. The network, the template and the decoded frames are set up
// once: only the detections are timed, and the set-up is not repeated.
class DetectorCalibration {
public:
  DetectorCalibration(const mt::DetectorParams& dp, const std::string& data)
      : det_(mt::Detector::create(dp)) {
    const auto seq =
        mt::eval::load_sequence((fs::path(data) / "multi" / "tud_stadtmitte_a").string());
    const mt::Box box = *seq.truth.begin()->second[0];
    // Frames decoded beforehand (a PNG decode between detections would also
    // flush the caches the pipeline keeps warm).
    for (size_t i = 0; i < 20; ++i)
      frames_.push_back(mt::DetectorFrame::from(seq.load_frame(i)));
    tmpl_ = det_->make_template(frames_[0], box);
    q_.centre = q_.window_centre = box.centre();
    q_.prior = {box.w, box.h};
    q_.crop_side = det_->standard_crop_side(q_.prior);
  }

  // The median of `repeats` detections, after 5 unmeasured ones.
  double median_ms(int repeats) {
    std::vector<double> ms;
    for (int i = 0; i < repeats + 5; ++i) {
      const mt::DetectorFrame& f = frames_[size_t(i) % frames_.size()];
      const auto t0 = std::chrono::steady_clock::now();
      det_->detect(f, *tmpl_, q_);
      const double t =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (i >= 5)
        ms.push_back(t);
    }
    return quantile(ms, 0.5);
  }

private:
  std::unique_ptr<mt::Detector> det_;
  std::vector<mt::DetectorFrame> frames_;
  std::unique_ptr<mt::TargetTemplate> tmpl_;
  mt::SearchRequest q_;
};

// The same detections on every core at once, one detector per thread: the
// median over all of them. One thread alone has the memory bus and the
// shared cache to itself, and on a virtual machine it may run on the one
// core that is not being lent elsewhere at that moment; all cores at once
// is what the pipeline gets. Beside the one-thread figure it tells how much
// of a shortfall at saturation is the machine's own scaling.
class AllCoreCalibration {
public:
  AllCoreCalibration(const mt::DetectorParams& dp, const std::string& data, int cores) {
    for (int i = 0; i < cores; ++i)
      each_.push_back(std::make_unique<DetectorCalibration>(dp, data));
  }

  double median_ms(int repeats) {
    std::vector<double> medians(each_.size());
    std::vector<std::thread> threads;
    for (size_t i = 0; i < each_.size(); ++i)
      threads.emplace_back([&, i] { medians[i] = each_[i]->median_ms(repeats); });
    for (auto& t : threads)
      t.join();
    return quantile(medians, 0.5);
  }

private:
  std::vector<std::unique_ptr<DetectorCalibration>> each_;
};

struct Result {
  int streams = 0, targets = 0;
  double seconds = 0;
  double offered_tfps = 0, sustained_tfps = 0;
  double fps_min = 0, fps_mean = 0;
  uint64_t captured = 0, dropped = 0;
  double p50_ms = 0, p99_ms = 0;
  double cpu_cores = 0; // CPU seconds per wall second (2 = both cores busy)
  // --auto-targets: the object detector's runs, their median, and their
  // share of the CPU time the process spent.
  uint64_t object_runs = 0;
  double object_ms_p50 = 0, object_share = 0;
  // Where the CPU time went, as shares of the process's CPU seconds: Decode
  // and Detection the threads' own CPU time (the captures', conversion to
  // BGR included, and the workers' on the targets; Conversion: that part
  // alone); the other stages their time at work (wall, so a thread
  // preempted mid-frame counts the wait). The capture's CPU time per frame,
  // and the RTSP server's cores (--rtsp), which share the machine.
  std::map<std::string, double> stage_share;
  double read_cpu_ms = 0, convert_cpu_ms = 0;
  double rtsp_server_cores = 0;
  bool realtime = false;
  double fps = 25;
  std::array<double, 2> detector_ms{}; // calibration before and after the run
  double limit = 0;                    // cores × 1000 / the faster of the two
  // The same with every core detecting at once (AllCoreCalibration).
  std::array<double, 2> detector_ms_all_cores{};
  double limit_all_cores = 0;
  std::vector<LatencySample> slowest; // the slowest frames, slowest first
  int64_t armed_ns = 0;               // when measuring began (steady clock)
  int attempts = 1;
  bool steady = true; // the two calibrations agreed within 10 %
  json to_json() const {
    return {{"streams", streams},
            {"targets_per_stream", targets},
            {"seconds", seconds},
            {"offered_target_fps", offered_tfps},
            {"sustained_target_fps", sustained_tfps},
            {"fps_min", fps_min},
            {"fps_mean", fps_mean},
            {"captured", captured},
            {"dropped", dropped},
            {"latency_p50_ms", p50_ms},
            {"latency_p99_ms", p99_ms},
            {"cpu_cores", cpu_cores},
            {"object_detector_runs", object_runs},
            {"object_detector_ms_p50", object_ms_p50},
            {"object_detector_cpu_share", object_share},
            {"cpu_share", stage_share},
            {"capture_cpu_ms_per_frame", read_cpu_ms},
            {"conversion_cpu_ms_per_frame", convert_cpu_ms},
            {"rtsp_server_cores", rtsp_server_cores},
            {"realtime", realtime},
            {"fps", fps},
            {"detector_ms_before_after", detector_ms},
            {"limit_target_fps", limit},
            {"detector_ms_all_cores_before_after", detector_ms_all_cores},
            {"limit_all_cores_target_fps", limit_all_cores},
            {"slowest_frames", slowest_json()},
            {"attempts", attempts},
            {"steady", steady}};
  }
  json slowest_json() const {
    json a = json::array();
    for (const auto& f : slowest)
      a.push_back({{"captured_s", double(f.capture_ns - armed_ns) * 1e-9},
                   {"stream", f.stream},
                   {"sequence", f.sequence},
                   {"latency_ms", f.ms}});
    return a;
  }
};

// What one run plays and how: the clip, the detector and the timings.
struct RunSetup {
  Clip clip;
  mt::DetectorParams dp;
  double warmup_s = 3, seconds = 10;
  int workers = 0;
  std::optional<mt::MaskMethod> masks; // masks for every target with this method, or none
  // Streams start a fraction of a frame period apart (--phases spread), or
  // together (--phases together).
  bool phases_spread = true;
  // --auto-targets N: no targets given; the object detector looks every N
  // frames and starts up to M per stream itself (0: the M people given).
  int auto_every = 0;
  // --rtsp: the server streams read the clip from (else the file, paced).
  const motiontrack::tools::RtspServerProcess* rtsp = nullptr;
};

// n streams of the looped clip at `fps`, each tracking m of its people.
std::vector<mt::StreamParams> bench_streams(const RunSetup& setup, int n, int m, double fps) {
  std::vector<mt::StreamParams> streams;
  for (int i = 0; i < n; ++i) {
    mt::StreamParams s;
    s.id = "cam" + std::to_string(i);
    if (setup.rtsp) {
      s.source.uri = setup.rtsp->url(); // live: the server paces it
    } else {
      s.source.uri = setup.clip.file;
      s.source.realtime = true;
      s.source.loop = true;
      s.source.fps = fps;
    }
    if (setup.masks) {
      s.masks = true;
      s.mask_method = *setup.masks;
    }
    if (setup.auto_every > 0) {
      s.auto_targets.enabled = true;
      s.auto_targets.every_frames = setup.auto_every;
      s.auto_targets.rules.max_targets = m;
    } else {
      for (int j = 0; j < m; ++j)
        s.targets.push_back({setup.clip.people[size_t(j) % setup.clip.people.size()], ""});
    }
    streams.push_back(s);
  }
  return streams;
}

// What the sink recorded and the streams counted over `wall` seconds.
void fill_result(Result& r, LatencySink& sink, const std::vector<mt::StreamParams>& streams,
                 const std::vector<mt::StreamStatus>& before,
                 const std::vector<mt::StreamStatus>& after, double wall) {
  const int n = int(streams.size());
  r.sustained_tfps = double(sink.target_frames()) / wall;
  const auto frames = sink.frames();
  r.fps_min = 1e9;
  for (int i = 0; i < n; ++i) {
    r.captured += after[i].captured - before[i].captured;
    r.dropped += after[i].dropped - before[i].dropped;
    const auto it = frames.find(streams[i].id);
    const double fps = it == frames.end() ? 0 : double(it->second) / wall;
    r.fps_min = std::min(r.fps_min, fps);
    r.fps_mean += fps / n;
  }
  auto samples = sink.samples();
  std::vector<double> lat;
  for (const auto& x : samples)
    lat.push_back(x.ms);
  r.p50_ms = quantile(lat, 0.5);
  r.p99_ms = quantile(lat, 0.99);
  // The eight slowest frames: what the top of the distribution is made of.
  const size_t worst = std::min(samples.size(), size_t(8));
  std::partial_sort(samples.begin(), samples.begin() + ptrdiff_t(worst), samples.end(),
                    [](const auto& a, const auto& b) { return a.ms > b.ms; });
  r.slowest.assign(samples.begin(), samples.begin() + ptrdiff_t(worst));
  r.realtime = r.dropped == 0 && r.fps_min >= 0.99 * r.fps;
}

// Each stage's seconds so far over every stream, the captures' CPU seconds
// and their conversion's, and the frames read.
struct StageSeconds {
  std::array<double, mt::kStageCount> stage{};
  double read_cpu = 0, convert_cpu = 0, detect_cpu = 0;
  uint64_t captured = 0;
};

StageSeconds stage_seconds(const mt::LivePipeline& p) {
  StageSeconds t;
  for (const auto& m : p.metrics()) {
    for (int k = 0; k < mt::kStageCount; ++k)
      t.stage[size_t(k)] += m.stage[size_t(k)]->sum_s();
    t.read_cpu += m.status.read_cpu_s;
    t.convert_cpu += m.status.convert_cpu_s;
    t.detect_cpu += m.status.detect_cpu_s;
    t.captured += m.status.captured;
  }
  return t;
}

void fill_shares(Result& r, const StageSeconds& a, const StageSeconds& b, double cpu) {
  if (cpu <= 0)
    return;
  for (int k = 0; k < mt::kStageCount; ++k) {
    const mt::Stage stage = mt::Stage(k);
    const double seconds = stage == mt::Stage::Decode ? b.read_cpu - a.read_cpu
                           : stage == mt::Stage::Detection
                               ? b.detect_cpu - a.detect_cpu
                               : b.stage[size_t(k)] - a.stage[size_t(k)];
    r.stage_share[mt::to_string(stage)] = seconds / cpu;
  }
  r.stage_share["conversion"] = (b.convert_cpu - a.convert_cpu) / cpu;
  const double frames = double(b.captured - a.captured);
  if (frames > 0) {
    r.read_cpu_ms = 1e3 * (b.read_cpu - a.read_cpu) / frames;
    r.convert_cpu_ms = 1e3 * (b.convert_cpu - a.convert_cpu) / frames;
  }
}

// The object detector's runs and seconds so far, over every stream.
std::pair<uint64_t, double> object_detector_time(const mt::LivePipeline& p) {
  uint64_t runs = 0;
  double seconds = 0;
  for (const auto& m : p.metrics()) {
    runs += m.stage[int(mt::Stage::Objects)]->count();
    seconds += m.stage[int(mt::Stage::Objects)]->sum_s();
  }
  return {runs, seconds};
}

Result run(const RunSetup& setup, int n, int m, double fps = 25) {
  const std::vector<mt::StreamParams> streams = bench_streams(setup, n, m, fps);
  mt::LivePipelineParams lp;
  lp.workers = setup.workers;
  // Independent cameras' frames arrive at unrelated moments. Streams
  // started together would have every frame of every stream due at once,
  // each queueing behind the others', which is the worst case, not the
  // usual one. So (phases_spread) stream i starts i/N of a frame period
  // after the first, their frames evenly spread; otherwise all at once.
  mt::LivePipeline p(lp, mt::TrackerParams::variant("full"), setup.dp,
                     setup.phases_spread ? std::vector<mt::StreamParams>{streams[0]} : streams);
  auto sink = std::make_shared<LatencySink>();
  p.add_sink(sink);
  const auto started = std::chrono::steady_clock::now();
  p.start();
  if (setup.phases_spread)
    for (int i = 1; i < n; ++i) {
      std::this_thread::sleep_until(started + std::chrono::duration<double>(i / (n * fps)));
      const std::string refused = p.add_stream(streams[size_t(i)]);
      if (!refused.empty())
        throw std::runtime_error("cannot add stream " + streams[size_t(i)].id + ": " + refused);
    }
  std::this_thread::sleep_for(std::chrono::duration<double>(setup.warmup_s));
  const auto before = p.status();
  const auto [objects_runs0, objects_s0] = object_detector_time(p);
  const StageSeconds stages0 = stage_seconds(p);
  const double server0 = setup.rtsp ? setup.rtsp->cpu_seconds() : 0;
  const double cpu0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  sink->armed = true;
  std::this_thread::sleep_for(std::chrono::duration<double>(setup.seconds));
  sink->armed = false;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = cpu_seconds() - cpu0;
  const double server_cpu = setup.rtsp ? setup.rtsp->cpu_seconds() - server0 : 0;
  const StageSeconds stages1 = stage_seconds(p);
  const auto [objects_runs1, objects_s1] = object_detector_time(p);
  const auto after = p.status();
  double objects_p50_s = 0;
  for (const auto& m : p.metrics())
    objects_p50_s = std::max(objects_p50_s, m.stage[int(mt::Stage::Objects)]->quantile_s(0.5));
  p.stop();

  Result r;
  r.streams = n;
  r.targets = m;
  r.fps = fps;
  r.seconds = wall;
  r.offered_tfps = fps * n * m;
  r.cpu_cores = cpu / wall;
  r.armed_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(t0.time_since_epoch()).count();
  fill_result(r, *sink, streams, before, after, wall);
  r.object_runs = objects_runs1 - objects_runs0;
  r.object_ms_p50 = objects_p50_s * 1e3;
  r.object_share = cpu > 0 ? (objects_s1 - objects_s0) / cpu : 0;
  fill_shares(r, stages0, stages1, cpu);
  r.rtsp_server_cores = server_cpu / wall;
  spdlog::info("{}x{} at {:.1f} fps: offered {:.0f} tf/s, sustained {:.1f} tf/s, fps min {:.1f}, "
               "dropped {} of {}, "
               "latency p50 {:.1f} ms p99 {:.1f} ms, CPU {:.2f} cores{}",
               n, m, fps, r.offered_tfps, r.sustained_tfps, r.fps_min, r.dropped, r.captured,
               r.p50_ms, r.p99_ms, r.cpu_cores, r.realtime ? ", real time" : "");
  if (r.object_runs > 0)
    spdlog::info("  object detector: {} runs, p50 {:.1f} ms, {:.0f} % of the CPU time",
                 r.object_runs, r.object_ms_p50, 100 * r.object_share);
  std::string shares;
  for (const auto& [stage, share] : r.stage_share)
    shares += fmt::format(" {} {:.0f} %,", stage, 100 * share);
  spdlog::info("  CPU:{} capture {:.2f} ms a frame (conversion {:.2f}){}", shares, r.read_cpu_ms,
               r.convert_cpu_ms,
               setup.rtsp ? fmt::format(", RTSP server {:.2f} cores", r.rtsp_server_cores) : "");
  return r;
}

struct BenchOptions {
  std::string models, data, work = (fs::temp_directory_path() / "motiontrack-bench").string();
  std::string out_json, detector = "nanotrack-v2", backend = "auto", masks;
  std::string phases = "spread";
  int auto_every = 0;
  double seconds = 10, warmup = 3;
  int workers = 0, max_streams = 4, max_targets = 0;
  std::vector<std::string> only;
  std::string camera; // "": the 640x480 clip as before; else 480p | 720p | 1080p
  bool rtsp = false;
  std::vector<int> curve;             // targets per stream of each capacity-curve row
  std::string plot;                   // --plot: write the curves of --from here, run nothing
  std::vector<std::string> plot_from; // JSON files of --curve runs
};

// "NxM" of --only: streams and targets per stream, 1..64 each.
std::pair<int, int> parse_configuration(const std::string& cfg) {
  int n = 0, m = 0;
  char x = 0;
  std::istringstream in(cfg);
  if (!(in >> n >> x >> m) || x != 'x' || n < 1 || m < 1 || n > 64 || m > 64)
    throw std::runtime_error("--only: '" + cfg + "' is not NxM (1..64 each)");
  return {n, m};
}

// The benchmark's runs, each bracketed by calibrations, and the JSON of
// all of them.
class Bench {
public:
  Bench(const BenchOptions& o, RunSetup setup, const std::string& data)
      : o_(o), setup_(std::move(setup)), calibration_(setup_.dp, data),
        cores_(int(std::max(1u, std::thread::hardware_concurrency()))),
        all_cores_(setup_.dp, data, cores_),
        people_(o.max_targets > 0 ? o.max_targets : int(setup_.clip.people.size())) {
    out_["masks"] = o.masks.empty() ? "off" : o.masks;
    out_["detector"] = o.detector;
    out_["precision"] = "fp32";
    out_["backend"] = setup_.dp.backend;
    out_["cores"] = cores_;
    out_["seconds_per_run"] = o.seconds;
    out_["phases"] = o.phases;
    out_["auto_targets_every"] = o.auto_every;
    out_["camera"] = o.camera.empty() ? "640x480 clip" : o.camera;
    out_["source"] = o.rtsp ? "rtsp" : "file";
  }

  // --only: just these configurations at 25 fps.
  void only();
  // --curve: for each M, the most streams of M targets in real time.
  void curve();
  // The saturation, 70 % load and real-time sweep runs, each judged.
  void full();
  void write() const;
  void set(const std::string& key, const json& value) {
    if (!value.is_null())
      out_[key] = value;
  }

private:
  Result steady_run(int n, int m, const std::function<double(double)>& fps_for_limit);
  Result steady_run_at_25(int n, int m) {
    return steady_run(n, m, [](double) { return 25.0; });
  }
  Result saturation();
  Result load70(double limit);
  void realtime_sweep(double limit);
  // The largest real-time N×M for n streams, stepping m from near 90 % of
  // the limit to the boundary; every run in `sweep`.
  Result sweep_streams(int n, double limit, json& sweep);

  const BenchOptions& o_;
  const RunSetup setup_;
  DetectorCalibration calibration_;
  const int cores_;
  AllCoreCalibration all_cores_;
  const int people_;
  json out_;
};

// This shared machine's speed drifts, at times by tens of per cent within a
// minute. So every run is bracketed by a detector calibration (100
// detections on one thread), and it counts only when the two agree within
// 10 %; otherwise it is run again (up to kAttempts times, then kept and
// flagged). The limit of a run is cores × 1000 / the faster of its two
// calibrations, which makes the ratio to it the stricter.
Result Bench::steady_run(int n, int m, const std::function<double(double)>& fps_for_limit) {
  constexpr int kAttempts = 6;
  Result r;
  for (int attempt = 1; attempt <= kAttempts; ++attempt) {
    const double a0 = all_cores_.median_ms(100);
    const double d0 = calibration_.median_ms(100);
    const double fps = fps_for_limit(cores_ * 1000.0 / d0);
    r = run(setup_, n, m, fps);
    const double d1 = calibration_.median_ms(100);
    const double a1 = all_cores_.median_ms(100);
    r.detector_ms = {d0, d1};
    r.limit = cores_ * 1000.0 / std::min(d0, d1);
    r.detector_ms_all_cores = {a0, a1};
    r.limit_all_cores = cores_ * 1000.0 / std::min(a0, a1);
    spdlog::info("  detector {:.2f} → {:.2f} ms alone, {:.2f} → {:.2f} ms on all {} cores at once",
                 d0, d1, a0, a1, cores_);
    r.attempts = attempt;
    r.steady = std::abs(d1 / d0 - 1) <= 0.10;
    if (r.steady)
      break;
    spdlog::warn("machine speed drifted during the run (detector {:.2f} → {:.2f} ms): again", d0,
                 d1);
  }
  return r;
}

void Bench::only() {
  json runs = json::array();
  for (const std::string& cfg : o_.only) {
    const auto [n, m] = parse_configuration(cfg);
    const Result r = steady_run_at_25(n, m);
    runs.push_back(r.to_json());
    spdlog::info("{}x{} at 25 fps, masks {}: {} (fps min {:.1f}), {} dropped, capture to "
                 "publish p50 {:.1f} ms, p99 {:.1f} ms",
                 n, m, o_.masks.empty() ? "off" : o_.masks,
                 r.realtime ? "real time" : "NOT real time", r.fps_min, r.dropped, r.p50_ms,
                 r.p99_ms);
  }
  out_["only"] = runs;
}

void Bench::curve() {
  json rows = json::array();
  for (const int m : o_.curve) {
    json runs = json::array();
    int largest = 0;
    for (int n = 1; n <= o_.max_streams; ++n) {
      const Result r = steady_run_at_25(n, m);
      runs.push_back(r.to_json());
      if (!r.realtime)
        break; // more streams will not be real time either
      largest = n;
    }
    spdlog::info("{} targets a stream: at most {} streams in real time", m, largest);
    rows.push_back(
        {{"targets_per_stream", m}, {"largest_realtime_streams", largest}, {"runs", runs}});
  }
  out_["curve"] = rows;
}

// Enough streams of all the people to offer ≥ 1.5 × the limit.
Result Bench::saturation() {
  const double d_first = calibration_.median_ms(200);
  const double first_limit = cores_ * 1000.0 / d_first;
  spdlog::info("detector {}: {:.2f} ms per detection on one thread; limit {} cores × 1000 / "
               "{:.2f} = {:.1f} target-frames/s",
               o_.detector, d_first, cores_, d_first, first_limit);
  int sat_n = 1;
  while (25.0 * sat_n * people_ < 1.5 * first_limit)
    ++sat_n;
  const Result sat = steady_run_at_25(sat_n, people_);
  out_["detector_ms"] = std::min(sat.detector_ms[0], sat.detector_ms[1]);
  out_["limit_target_fps"] = sat.limit;
  out_["saturation"] = sat.to_json();
  out_["saturation"]["ratio_to_limit"] = sat.sustained_tfps / sat.limit;
  out_["saturation"]["ratio_to_all_cores_limit"] = sat.sustained_tfps / sat.limit_all_cores;
  return sat;
}

// Two streams, M targets each, paced at the frame rate that offers exactly
// 70 % of the limit measured just before the run.
Result Bench::load70(double limit) {
  const int light_n = 2;
  const int light_m = std::clamp(int(std::lround(0.7 * limit / (25.0 * light_n))), 1, people_);
  const Result light =
      steady_run(light_n, light_m, [&](double lim) { return 0.7 * lim / (light_n * light_m); });
  out_["load70"] = light.to_json();
  out_["load70"]["offered_ratio_to_limit"] = light.offered_tfps / light.limit;
  return light;
}

Result Bench::sweep_streams(int n, double limit, json& sweep) {
  int m = std::min(std::max(1, int(std::floor(0.9 * limit / (25.0 * n)))), people_);
  Result r = steady_run_at_25(n, m);
  // Step up while real time, down while not, to the boundary.
  if (r.realtime) {
    while (m < people_) {
      Result up = steady_run_at_25(n, m + 1);
      sweep.push_back(up.to_json());
      if (!up.realtime)
        break;
      r = up;
      ++m;
    }
  } else {
    while (m > 1 && !r.realtime) {
      sweep.push_back(r.to_json());
      r = steady_run_at_25(n, --m);
    }
  }
  sweep.push_back(r.to_json());
  return r;
}

// The largest N×M in real time, for 1..max_streams streams.
void Bench::realtime_sweep(double limit) {
  json sweep = json::array();
  int largest = 0;
  std::string largest_cfg;
  for (int n = 1; n <= o_.max_streams; ++n) {
    const Result r = sweep_streams(n, limit, sweep);
    const std::string cfg = std::to_string(n) + "x" + std::to_string(r.targets);
    if (r.realtime && n * r.targets > largest)
      largest = n * r.targets, largest_cfg = cfg;
    else if (r.realtime && n * r.targets == largest)
      largest_cfg += ", " + cfg;
    if (!r.realtime)
      break; // more streams will not be real time either
  }
  out_["realtime_sweep"] = sweep;
  out_["largest_realtime"] = {{"config", largest_cfg}, {"target_streams", largest}};
  spdlog::info("largest real-time N×M: {}", largest_cfg.empty() ? "none" : largest_cfg);
}

void Bench::full() {
  const Result sat = saturation();
  const double limit = sat.limit;
  const Result light = load70(limit);
  realtime_sweep(limit);
  const double ratio = sat.sustained_tfps / limit;
  const bool sat_ok = ratio >= 0.85;
  const bool light_ok = light.dropped == 0 && light.p99_ms <= 2 * light.p50_ms;
  out_["met"] = {{"saturation_ge_85pct", sat_ok}, {"load70_zero_drops_p99_le_2x_p50", light_ok}};
  spdlog::info(
      "saturation {}x{}: {:.1f} of {:.1f} target-frames/s = {:.0f} % of the limit (≥ 85 %: {})",
      sat.streams, people_, sat.sustained_tfps, limit, 100 * ratio, sat_ok ? "met" : "NOT met");
  spdlog::info("  beside it, with every core detecting at once: {:.2f} ms a detection, limit "
               "{:.1f} target-frames/s, saturation {:.0f} % of that",
               std::min(sat.detector_ms_all_cores[0], sat.detector_ms_all_cores[1]),
               sat.limit_all_cores, 100 * sat.sustained_tfps / sat.limit_all_cores);
  spdlog::info(
      "70 % load {}x{} ({:.0f} %): {} drops, p50 {:.1f} ms, p99 {:.1f} ms = {:.2f} × p50 ({})",
      light.streams, light.targets, 100 * light.offered_tfps / light.limit, light.dropped,
      light.p50_ms, light.p99_ms, light.p99_ms / std::max(1e-9, light.p50_ms),
      light_ok ? "met" : "NOT met");
  if (!sat.steady || !light.steady)
    spdlog::warn("the machine's speed drifted during a gated run even after 6 attempts: "
                 "read its figures with care (see detector_ms_before_after in the JSON)");
}

void Bench::write() const {
  if (o_.out_json.empty())
    return;
  std::ofstream f(o_.out_json);
  f << out_.dump(2) << "\n";
  f.close();
  if (!f)
    throw std::runtime_error("cannot write " + o_.out_json);
  spdlog::info("wrote {}", o_.out_json);
}

void add_options(CLI::App& app, BenchOptions& o) {
  app.add_option("--models", o.models,
                 "NanoTrack models folder (default: MOTIONTRACK_MODELS, ../shared/models)");
  app.add_option("--data", o.data, "data folder (default: MOTIONTRACK_DATA, ../shared/data)");
  app.add_option("--work-dir", o.work, "where the encoded clip is kept");
  app.add_option("--seconds", o.seconds, "measured time per configuration");
  app.add_option("--warmup", o.warmup, "seconds run before measuring");
  app.add_option("--workers", o.workers, "detection workers (0: one per core)");
  app.add_option("--max-streams", o.max_streams,
                 "the real-time sweep goes up to this many streams");
  app.add_option("--max-targets", o.max_targets,
                 "targets per stream at most (0: the clip's 7 people; more repeats them)")
      ->check(CLI::Range(0, 64));
  app.add_option("--detector", o.detector, "nanotrack-v2 | nanotrack-v3");
  app.add_option("--backend", o.backend, "auto | xnnpack | opencv")->capture_default_str();
  app.add_option("--json", o.out_json, "write the results here");
  app.add_option("--masks", o.masks, "every target gets a mask by this method: colour | grabcut")
      ->check(CLI::IsMember({"colour", "grabcut"}));
  app.add_option("--phases", o.phases,
                 "spread: stream i starts i/N of a frame period after the first (independent "
                 "cameras); together: all at once, every frame of every stream due together")
      ->check(CLI::IsMember({"spread", "together"}))
      ->capture_default_str();
  app.add_option("--auto-targets", o.auto_every,
                 "no targets given: each stream's object detector (YOLOX-nano) looks every this "
                 "many frames and starts up to M targets itself (0: the clip's people given)")
      ->check(CLI::Range(0, 1000));
  app.add_option("--only", o.only,
                 "run just these NxM configurations at 25 fps (e.g. 2x4), no saturation or sweep")
      ->delimiter(',');
  app.add_option("--camera", o.camera,
                 "play camera-like H.264 of this size instead of the clip: 480p | 720p | 1080p")
      ->check(CLI::IsMember({"480p", "720p", "1080p"}));
  app.add_flag("--rtsp", o.rtsp, "serve the clip over RTSP from 127.0.0.1 (one session a stream)");
  app.add_option("--curve", o.curve,
                 "for each of these targets-per-stream counts, the most streams in real time "
                 "(up to --max-streams), no saturation or sweep")
      ->delimiter(',')
      ->check(CLI::Range(1, 64));
  app.add_option("--plot", o.plot, "write a PNG of the capacity curves in --from, run nothing");
  app.add_option("--from", o.plot_from, "JSON files of --curve runs, for --plot")->delimiter(',');
}

// The PNG of capacity curves: one line per --curve JSON, a point per row
// (the most streams in real time, and the targets they carry).
void plot_curves(const BenchOptions& o) {
  std::vector<mt::eval::CapacitySeries> series;
  for (const std::string& file : o.plot_from) {
    std::ifstream in(file);
    const json j = json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.contains("curve"))
      throw std::runtime_error(file + ": not the JSON of a --curve run");
    mt::eval::CapacitySeries s;
    s.name = j.value("camera", std::string("?")) + " " + j.value("precision", std::string("fp32"));
    for (const json& row : j["curve"])
      s.points.push_back(
          {row.value("largest_realtime_streams", 0), row.value("targets_per_stream", 0)});
    series.push_back(std::move(s));
  }
  mt::eval::write_capacity_plot(o.plot, "Targets tracked in real time (25 fps) on this machine",
                                series);
  spdlog::info("wrote {}", o.plot);
}

int bench(BenchOptions o) {
  if (!o.plot.empty()) {
    plot_curves(o);
    return 0;
  }
  cv::setNumThreads(1);
  o.models = mt::resolve_models_dir(o.models);
  o.data = mt::resolve_data_dir(o.data);
  if (o.models.empty() || o.data.empty())
    throw std::runtime_error("needs the NanoTrack models and the data folder (--models, --data)");
  fs::create_directories(o.work);
  RunSetup setup;
  setup.dp.kind = mt::parse_detector_kind(o.detector);
  setup.dp.model_dir = (fs::path(o.models) / o.detector).string();
  setup.dp.backend = o.backend;
  setup.dp.backend = mt::resolve_detector_backend(setup.dp);
  setup.clip = o.camera.empty() ? make_clip(o.data, o.work)
                                : make_camera_clip(o.data, o.work, camera_format(o.camera));
  std::unique_ptr<motiontrack::tools::RtspServerProcess> rtsp;
  if (o.rtsp) {
    rtsp = serve_over_rtsp(setup.clip.file);
    setup.rtsp = rtsp.get();
  }
  setup.warmup_s = o.warmup;
  setup.seconds = o.seconds;
  setup.workers = o.workers;
  if (!o.masks.empty())
    setup.masks = mt::parse_mask_method(o.masks);
  setup.phases_spread = o.phases == "spread";
  setup.auto_every = o.auto_every;
  const json decode = o.camera.empty() ? json() : decode_comparison(setup.clip.file);
  Bench b(o, std::move(setup), o.data);
  b.set("decode", decode);
  if (!o.curve.empty())
    b.curve();
  else if (o.only.empty())
    b.full();
  else
    b.only();
  b.write();
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"MotionTrack live pipeline benchmark"};
  BenchOptions o;
  add_options(app, o);
  CLI11_PARSE(app, argc, argv);
  try {
    return bench(o);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
