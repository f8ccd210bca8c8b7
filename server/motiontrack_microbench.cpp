// motiontrack-microbench: small timings of single units, through Google
// Benchmark (medians over repetitions; --benchmark_format=json for files).
//   SyntheticSceneReady/<frames>: a synthetic scene of that length built
//     and its first frame rendered (what a synthetic stream waits for
//     before it goes live);
//   SyntheticSceneFrame: one frame of a running scene (tiles already seen);
//   OnnxClipRewrite/<v>: the in-memory Clip rewrite of a shipped NanoTrack
//     head (done once per model load).
#include <filesystem>
#include <fstream>
#include <iterator>

#include <benchmark/benchmark.h>

#include "pipeline/onnx_clip_rewrite.h"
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

BENCHMARK_MAIN();
