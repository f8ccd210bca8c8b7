// motiontrack-microbench: small timings of single units, through Google
// Benchmark (medians over repetitions; --benchmark_format=json for files).
//   SyntheticSceneReady/<frames>: a synthetic scene of that length built
//     and its first frame rendered (what a synthetic stream waits for
//     before it goes live);
//   SyntheticSceneFrame: one frame of a running scene (tiles already seen);
//   OnnxClipRewrite/<v>: the in-memory Clip rewrite of a shipped NanoTrack
//     head (done once per model load);
//   DetectorSearch/<v>/<backend>: one NanoTrack detection (255 crop,
//     backbone, head, post-processing) on one thread, backend 0 = OpenCV
//     DNN, 1 = XNNPACK; DetectorTemplate: one template (127 crop and
//     backbone); DetectorLoad: a detector made (models read, converted);
//   CameraMotion/<parts>: one frame's camera-motion estimate (correspondences
//     and homography) against a reference 5 frames back, on the synthetic
//     scene (640x480, panning and shaking), with both kinds of
//     correspondences (3), LK flow only (1), ORB only (2), neither (0: the
//     grey conversion, downscale and mask alone); CameraMotionReference: a
//     frame made the reference (once per slice of n frames).
#include <filesystem>
#include <fstream>
#include <iterator>

#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>

#include "pipeline/camera_motion.h"
#include "pipeline/detector.h"
#include "pipeline/onnx/clip_rewrite.h"
#include "pipeline/synthetic_scene.h"

#ifndef MOTIONTRACK_SOURCE_DIR
#define MOTIONTRACK_SOURCE_DIR "."
#endif

namespace mt = motiontrack;

static void SyntheticSceneReady(benchmark::State& state) {
  mt::SyntheticSceneParams p;
  p.frames = int(state.range(0));
  for (auto _ : state) {
    const mt::SyntheticScene scene(p);
    benchmark::DoNotOptimize(scene.frame(0).data);
  }
}
BENCHMARK(SyntheticSceneReady)->Arg(250)->Arg(1000)->Unit(benchmark::kMillisecond);

static void SyntheticSceneFrame(benchmark::State& state) {
  mt::SyntheticSceneParams p;
  p.frames = 1000;
  const mt::SyntheticScene scene(p);
  for (int i = 0; i < 1000; ++i) // every tile of the scene seen once
    benchmark::DoNotOptimize(scene.frame(i).data);
  int i = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(scene.frame(i++ % 1000).data);
}
BENCHMARK(SyntheticSceneFrame)->Unit(benchmark::kMillisecond);

static void OnnxClipRewrite(benchmark::State& state) {
  const char* kind = state.range(0) == 2 ? "nanotrack-v2" : "nanotrack-v3";
  std::ifstream in(std::filesystem::path(MOTIONTRACK_SOURCE_DIR) / "models" / kind /
                       "upstream-head.onnx",
                   std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) {
    state.SkipWithError("models/ has no upstream head");
    return;
  }
  for (auto _ : state)
    benchmark::DoNotOptimize(mt::rewrite_clip_as_attributes(bytes).rewritten);
}
BENCHMARK(OnnxClipRewrite)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);

namespace {

mt::DetectorParams detector_params(const benchmark::State& state) {
  mt::DetectorParams p;
  p.kind = state.range(0) == 2 ? mt::DetectorKind::NanoTrackV2 : mt::DetectorKind::NanoTrackV3;
  p.model_dir =
      (std::filesystem::path(MOTIONTRACK_SOURCE_DIR) / "models" / mt::to_string(p.kind)).string();
  p.backend = state.range(1) == 0 ? "opencv" : "xnnpack";
  return p;
}

// A frame of the synthetic scene and its first target, as the tracker sees them.
struct DetectorScene {
  mt::SyntheticScene scene{mt::SyntheticSceneParams{}};
  mt::DetectorFrame frame = mt::DetectorFrame::from(scene.frame(10));
  mt::Box box = scene.truth(10).front();
};

void set_label(benchmark::State& state) {
  state.SetLabel(state.range(1) == 0 ? "opencv" : "xnnpack");
}

} // namespace

static void DetectorSearch(benchmark::State& state) {
  cv::setNumThreads(1);
  const DetectorScene s;
  const auto detector = mt::Detector::create(detector_params(state));
  const auto t = detector->make_template(s.frame, s.box);
  mt::SearchRequest q;
  q.centre = q.window_centre = s.box.centre();
  q.prior = {s.box.w, s.box.h};
  for (auto _ : state)
    benchmark::DoNotOptimize(detector->detect(s.frame, *t, q).confidence);
  set_label(state);
}
BENCHMARK(DetectorSearch)->ArgsProduct({{2, 3}, {0, 1}})->Unit(benchmark::kMillisecond);

static void DetectorTemplate(benchmark::State& state) {
  cv::setNumThreads(1);
  const DetectorScene s;
  const auto detector = mt::Detector::create(detector_params(state));
  for (auto _ : state)
    benchmark::DoNotOptimize(detector->make_template(s.frame, s.box).get());
  set_label(state);
}
BENCHMARK(DetectorTemplate)->ArgsProduct({{2, 3}, {0, 1}})->Unit(benchmark::kMillisecond);

static void DetectorLoad(benchmark::State& state) {
  cv::setNumThreads(1);
  const mt::DetectorParams p = detector_params(state);
  for (auto _ : state)
    benchmark::DoNotOptimize(mt::Detector::create(p).get());
  set_label(state);
}
BENCHMARK(DetectorLoad)->ArgsProduct({{2, 3}, {0, 1}})->Unit(benchmark::kMillisecond);

static void CameraMotionEstimate(benchmark::State& state) {
  cv::setNumThreads(1);
  mt::CameraMotionParams p;
  p.use_flow = state.range(0) & 1;
  p.use_features = state.range(0) & 2;
  const mt::SyntheticScene scene{mt::SyntheticSceneParams{}};
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 40; ++i)
    frames.push_back(scene.frame(i));
  mt::CameraMotion motion(p);
  int i = 0, applied = 0, n = 0;
  for (auto _ : state) {
    const int k = i++ % 35;
    if (k % 5 == 0) { // a new reference every 5 frames, outside the timing
      state.PauseTiming();
      motion.set_reference(frames[size_t(k)], scene.truth(k));
      state.ResumeTiming();
      continue;
    }
    const auto est = motion.estimate(frames[size_t(k)], scene.truth(k));
    applied += est.applied, ++n;
  }
  state.counters["applied"] = n ? double(applied) / n : 0;
}
BENCHMARK(CameraMotionEstimate)->Arg(3)->Arg(1)->Arg(2)->Arg(0)->Unit(benchmark::kMillisecond);

static void CameraMotionReference(benchmark::State& state) {
  cv::setNumThreads(1);
  const mt::SyntheticScene scene{mt::SyntheticSceneParams{}};
  const cv::Mat frame = scene.frame(0);
  mt::CameraMotion motion{mt::CameraMotionParams{}};
  for (auto _ : state)
    motion.set_reference(frame, scene.truth(0));
}
BENCHMARK(CameraMotionReference)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
