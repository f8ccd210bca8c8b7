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
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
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
#include "pipeline/eval/sequence.h"
#include "pipeline/live/live_pipeline.h"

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
};

// n streams of the looped clip at `fps`, each tracking m of its people.
std::vector<mt::StreamParams> bench_streams(const RunSetup& setup, int n, int m, double fps) {
  std::vector<mt::StreamParams> streams;
  for (int i = 0; i < n; ++i) {
    mt::StreamParams s;
    s.id = "cam" + std::to_string(i);
    s.source.uri = setup.clip.file;
    s.source.realtime = true;
    s.source.loop = true;
    s.source.fps = fps;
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
  const double cpu0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  sink->armed = true;
  std::this_thread::sleep_for(std::chrono::duration<double>(setup.seconds));
  sink->armed = false;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = cpu_seconds() - cpu0;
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
  spdlog::info("{}x{} at {:.1f} fps: offered {:.0f} tf/s, sustained {:.1f} tf/s, fps min {:.1f}, "
               "dropped {} of {}, "
               "latency p50 {:.1f} ms p99 {:.1f} ms, CPU {:.2f} cores{}",
               n, m, fps, r.offered_tfps, r.sustained_tfps, r.fps_min, r.dropped, r.captured,
               r.p50_ms, r.p99_ms, r.cpu_cores, r.realtime ? ", real time" : "");
  if (r.object_runs > 0)
    spdlog::info("  object detector: {} runs, p50 {:.1f} ms, {:.0f} % of the CPU time",
                 r.object_runs, r.object_ms_p50, 100 * r.object_share);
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
    out_["backend"] = setup_.dp.backend;
    out_["cores"] = cores_;
    out_["seconds_per_run"] = o.seconds;
    out_["phases"] = o.phases;
    out_["auto_targets_every"] = o.auto_every;
  }

  // --only: just these configurations at 25 fps.
  void only();
  // The saturation, 70 % load and real-time sweep runs, each judged.
  void full();
  void write() const;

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
}

int bench(BenchOptions o) {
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
  setup.clip = make_clip(o.data, o.work);
  setup.warmup_s = o.warmup;
  setup.seconds = o.seconds;
  setup.workers = o.workers;
  if (!o.masks.empty())
    setup.masks = mt::parse_mask_method(o.masks);
  setup.phases_spread = o.phases == "spread";
  setup.auto_every = o.auto_every;
  Bench b(o, std::move(setup), o.data);
  if (o.only.empty())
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
