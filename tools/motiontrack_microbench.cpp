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
//   NanoTrackBackbone/<v>/<precision>: the backbone alone on a 255 search
//     crop, 0 = fp32, 1 = 8 bits where XNNPACK has the operator (ranges
//     from half the developer clips; counter feature_rel_rms on the other
//     half); Int8ConvChain/<kind>/<precision>: six pointwise (0) or
//     depthwise (1) convolutions in fp32 or 8 bits, nothing between them;
//   FrameMean/<height>/<impl>: a frame's mean colour, 0 cv::mean, 1 ours;
//   SearchCrop/<kind>/<side>: one 255 px search crop of a square `side`
//     frame pixels across (640x480 synthetic frame, cropped around its
//     centre) as the detector's input: 0 = 8-bit warpAffine then conversion
//     to float (the older way), 1 = crop_square_float into the buffer (the
//     detector's);
//   CameraMotion/<parts>: one frame's camera-motion estimate (correspondences
//     and homography) against a reference 5 frames back, on the synthetic
//     scene (640x480, panning and shaking), with both kinds of
//     correspondences (3), LK flow only (1), ORB only (2), neither (0: the
//     grey conversion, downscale and mask alone); CameraMotionReference: a
//     frame made the reference (once per slice of n frames).
//   ShiTomasiOnWorkImage/<impl>: the reference's corners at the work size,
//     0 ours (pipeline/shi_tomasi), 1 OpenCV's goodFeaturesToTrack.
//   OrbOnWorkImage/<impl>: ORB's keypoints and descriptors at the work size,
//     0 ours (pipeline/orb_features: our FAST and descriptors), 1 OpenCV's
//     ORB. The same.
//   StreamMotionOnClip/<clip>/<mode>: the camera motion of a stream as the
//     tracker runs it (StreamMotion: a frame's correspondences and fit, a new
//     reference every 3 frames, the target's box kept out), over the first
//     60 frames of a developer clip of each frame size (../shared or
//     MOTIONTRACK_DATA; skipped without). mode 0: one INTER_AREA downscale
//     (the older way); 1: the current defaults (halvings, then bilinear);
//     2: halvings and ORB on demand (off by default: more failures); 3: the
//     default with LO-RANSAC (lo_ransac); 4: the default at a 160 px work
//     width; 5: 160 px and LO-RANSAC (3-5 tried, not adopted);
//     6: ORB on one pyramid level; 7: that and LK on two levels; 8: ORB on
//     one level, one refit round (refit_rounds) and the reference's corners
//     from pyramid level 1; 9: ORB on one level and one refit round (the
//     defaults); 10: ORB on two levels and one refit round; 11: ORB on two
//     levels, no refit (the older defaults). Modes 0 and 2-5 run on two ORB
//     levels with no refit, as they were first measured.
//     frame_s: seconds per frame.
//   GreyHalvingOnClip/<clip>/<impl>: the grey conversion and first halving of
//     a frame of each clip size, 0 fused (pipeline/grey_halve), 1 cvtColor
//     then INTER_AREA (the older way). The same pixels.
//   CameraMotionOnKnownWarps/<width>/<fit>: the estimate's error against a
//     known homography (8 random hand-held warps of each developer clip's
//     first frame; counters err_p50_px, err_p90_px, err_max_px: the worst
//     grid displacement in frame pixels) at a work width, fit 0 = RHO (the
//     older default, with ORB on two levels and no refit round),
//     1 = LO-RANSAC (OpenCV's USAC), 2 = RHO with ORB on one
//     level, 3 = that with one refit round and the corners of pyramid
//     level 1, 4 = RHO and one refit round, 5 = ORB on one level and one
//     refit round (the default; 2-5 were tried to choose it);
//     estimate_s: seconds per estimate.
//   DecodeClip/<clip>/<impl>: a whole H.264 file read to BGR frames, open to
//     end: the first 100 frames of the crowd clip (0, 640x480, what
//     motiontrack-bench streams) or of vot_ball1 (1, 1280x720), encoded once
//     by OpenCV's writer (x264's defaults), read by 0 ours
//     (pipeline/live/ffmpeg_video: one decoder thread) or 1 cv::VideoCapture
//     (OpenCV 4.6: a frame thread per core). The same pixels. CPU time is the
//     process's (all threads); items_per_second: frames per CPU second.
//   ObjectDetectorFrame/<backend>: YOLOX-nano on one 640x480 frame on one
//     thread (letterbox to 416 x 416, the network, decoding and
//     suppression), backend 0 = OpenCV DNN, 1 = XNNPACK; the synthetic
//     scene's frame (a crowd of textured shapes).
//   MaskInBox/<method>/<side>: one target's mask (0: colour, 1: grabcut) for
//     a box of that many pixels a side on a 854x480 frame (a disc on a
//     texture: DAVIS's frame size; 48 px is a pedestrian of the crowd clip).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "pipeline/common/channel_mean.h"
#include "pipeline/common/data_paths.h"
#include "pipeline/common/geometry.h"
#include "pipeline/detect/crop.h"
#include "pipeline/detect/detector.h"
#include "pipeline/detect/model_files.h"
#include "pipeline/detect/object_detector.h"
#include "pipeline/detect/onnx/clip_rewrite.h"
#include "pipeline/detect/onnx/onnx_graph.h"
#include "pipeline/detect/onnx/xnnpack_program.h"
#include "pipeline/detect/search_region.h"
#include "pipeline/eval/sequence.h"
#include "pipeline/live/sources/ffmpeg_video.h"
#include "pipeline/mask/mask_segmenter.h"
#include "pipeline/motion/camera_motion.h"
#include "pipeline/motion/grey_halve.h"
#include "pipeline/motion/orb_features.h"
#include "pipeline/motion/shi_tomasi.h"
#include "pipeline/motion/stream_motion.h"
#include "pipeline/scene/synthetic_scene.h"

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

static void ObjectDetectorFrame(benchmark::State& state) {
  cv::setNumThreads(1);
  mt::SyntheticScene scene{mt::SyntheticSceneParams{}};
  const cv::Mat frame = scene.frame(10);
  mt::ObjectDetectorParams p;
  p.model_dir = (std::filesystem::path(MOTIONTRACK_SOURCE_DIR) / "models" / "yolox-nano").string();
  p.backend = state.range(0) == 0 ? "opencv" : "xnnpack";
  const auto detector = mt::ObjectDetector::create(p);
  for (auto _ : state)
    benchmark::DoNotOptimize(detector->detect(frame).size());
  state.SetLabel(detector->backend());
}
BENCHMARK(ObjectDetectorFrame)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

static void SearchCrop(benchmark::State& state) {
  cv::setNumThreads(1);
  const DetectorScene s;
  const double side = double(state.range(1));
  const cv::Point2d centre(s.frame.bgr.cols / 2.0 + 0.3, s.frame.bgr.rows / 2.0 + 0.6);
  cv::Mat input(255, 255, CV_32FC3);
  for (auto _ : state) {
    if (state.range(0) == 0)
      mt::crop_square(s.frame.bgr, centre, side, 255, s.frame.fill).convertTo(input, CV_32F);
    else
      mt::crop_square_float(s.frame.bgr, centre, side, 255, s.frame.fill, input);
    benchmark::DoNotOptimize(input.data);
  }
  state.SetLabel(state.range(0) == 0 ? "warp+convert" : "float");
}
BENCHMARK(SearchCrop)->ArgsProduct({{0, 1}, {128, 255, 400, 800}})->Unit(benchmark::kMillisecond);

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

namespace {

// Crops a NanoTrack backbone sees, from developer clips: per clip 8 frames
// spread over it, the template crop (127) and the search crop (255) around
// the truth box. `half` 0 takes the clips of even index (sorted by name),
// 1 those of odd index, so that ranges calibrated on one half are judged
// on the other. The synthetic scene stands in without developer clips.
std::vector<cv::Mat> backbone_crops(int half, int side) {
  std::vector<cv::Mat> crops;
  const std::string data = mt::resolve_data_dir("");
  std::vector<std::string> dirs;
  if (!data.empty())
    for (const auto& e :
         std::filesystem::directory_iterator(std::filesystem::path(data) / "sequences"))
      if (e.is_directory())
        dirs.push_back(e.path().string());
  std::sort(dirs.begin(), dirs.end());
  for (size_t i = size_t(half); i < dirs.size(); i += 2) {
    const mt::eval::Sequence seq = mt::eval::load_sequence(dirs[i]);
    const auto& boxes = seq.truth.begin()->second;
    for (size_t k = 0; k < 8; ++k) {
      const size_t f = k * seq.frames.size() / 8;
      if (!boxes[f])
        continue;
      const mt::Box b = *boxes[f];
      const double context = mt::context_side(b.w, b.h);
      cv::Mat crop(side, side, CV_32FC3);
      mt::crop_square_float(seq.load_frame(f), b.centre(), context * side / 127.0, side,
                            cv::Scalar::all(114), crop);
      crops.push_back(crop);
    }
  }
  if (crops.empty()) {
    mt::SyntheticScene scene{mt::SyntheticSceneParams{}};
    for (int f = 5 + half; f < 60; f += 10) {
      const mt::Box b = scene.truth(f).front();
      cv::Mat crop(side, side, CV_32FC3);
      mt::crop_square_float(scene.frame(f), b.centre(), mt::context_side(b.w, b.h) * side / 127.0,
                            side, cv::Scalar::all(114), crop);
      crops.push_back(crop);
    }
  }
  return crops;
}

void set_crop(mt::XnnpackProgram& p, const cv::Mat& crop) {
  const auto in = p.input("input"); // NHWC: the crop's own order
  std::copy_n(crop.ptr<float>(), in.size(), in.data);
}

mt::onnx::Graph backbone_graph(int version) {
  return mt::onnx::read_graph(
      mt::read_model_file(std::filesystem::path(MOTIONTRACK_SOURCE_DIR) / "models" /
                          ("nanotrack-v" + std::to_string(version)) / "backbone.onnx"));
}

// Every computed value's range over the calibration half's crops, at both
// input sizes the tracker uses.
mt::int8::Ranges backbone_ranges(const mt::onnx::Graph& g) {
  mt::int8::Ranges ranges;
  for (int side : {127, 255}) {
    const std::vector<cv::Mat> crops = backbone_crops(0, side);
    const mt::int8::Ranges at_side =
        mt::calibrate(g, {{"input", {1, 3, size_t(side), size_t(side)}}}, int(crops.size()),
                      [&](mt::XnnpackProgram& p, int k) { set_crop(p, crops[size_t(k)]); });
    for (const auto& [name, r] : at_side) {
      const auto [it, added] = ranges.emplace(name, r);
      if (!added)
        it->second = {std::min(it->second.lo, r.lo), std::max(it->second.hi, r.hi)};
    }
  }
  return ranges;
}

double relative_rms(const mt::XnnpackProgram::Tensor& a, const mt::XnnpackProgram::Tensor& b) {
  double num = 0, den = 0;
  for (size_t i = 0; i < a.size(); ++i)
    num += std::pow(a.data[i] - b.data[i], 2), den += std::pow(a.data[i], 2);
  return std::sqrt(num / std::max(den, 1e-30));
}

} // namespace

// NanoTrackBackbone/<v>/<precision>: the backbone on one 255 search crop,
// one thread, precision 0 = fp32, 1 = 8 bits where XNNPACK has the
// operator (ranges calibrated on half the developer clips); counters
// feature_rel_rms (mean over the other half's crops, against fp32) and
// int8_nodes.
static void NanoTrackBackbone(benchmark::State& state) {
  const mt::onnx::Graph g = backbone_graph(int(state.range(0)));
  const mt::int8::Ranges ranges = state.range(1) == 1 ? backbone_ranges(g) : mt::int8::Ranges{};
  mt::XnnpackProgram::Options options;
  options.int8 = state.range(1) == 1 ? &ranges : nullptr;
  const std::map<std::string, std::vector<size_t>> dims = {{"input", {1, 3, 255, 255}}};
  mt::XnnpackProgram fp32(g, dims), program(g, dims, options);
  const std::vector<cv::Mat> held_out = backbone_crops(1, 255);
  double error = 0;
  for (const cv::Mat& crop : held_out) {
    set_crop(fp32, crop);
    set_crop(program, crop);
    fp32.run();
    program.run();
    error +=
        relative_rms(fp32.output("output"), program.output("output")) / double(held_out.size());
  }
  set_crop(program, held_out.front());
  for (auto _ : state)
    program.run();
  state.counters["feature_rel_rms"] = error;
  state.counters["int8_nodes"] = program.int8_nodes();
  state.SetLabel(state.range(1) == 1 ? "int8" : "fp32");
}
BENCHMARK(NanoTrackBackbone)->ArgsProduct({{2, 3}, {0, 1}})->Unit(benchmark::kMillisecond);

// Int8ConvChain/<kind>/<precision>: XNNPACK's own 8-bit kernels with no
// conversions between them, six convolutions + ReLU on [1, 96, 32, 32]:
// kind 0 pointwise (96 -> 96), 1 depthwise 3x3; precision 0 fp32, 1 int8.
// The ceiling of what 8 bits can gain with this XNNPACK on this CPU.
static void Int8ConvChain(benchmark::State& state) {
  const bool depthwise = state.range(0) == 1;
  const int64_t C = 96, k = depthwise ? 3 : 1, group = depthwise ? C : 1;
  mt::onnx::Graph g;
  g.inputs.push_back({"x", {1, C, 32, 32}});
  cv::RNG rng(1);
  std::string previous = "x";
  for (int l = 0; l < 6; ++l) {
    const std::string id = std::to_string(l);
    mt::onnx::Tensor w{
        {C, C / group, k, k}, std::vector<float>(size_t(C * C / group * k * k)), {}, true};
    for (float& v : w.floats)
      v = float(rng.gaussian(1.0 / std::sqrt(double(C / group * k * k))));
    g.constants["w" + id] = w;
    g.constants["b" + id] = mt::onnx::Tensor{{C}, std::vector<float>(size_t(C), 0.1f), {}, true};
    mt::onnx::Node conv, relu;
    conv.name = "conv" + id, conv.op_type = "Conv";
    conv.inputs = {previous, "w" + id, "b" + id}, conv.outputs = {"y" + id};
    conv.attributes["group"].i = group;
    conv.attributes["pads"].ints = {k / 2, k / 2, k / 2, k / 2};
    relu.name = "relu" + id, relu.op_type = "Relu", relu.inputs = {"y" + id},
    relu.outputs = {"z" + id};
    g.nodes.push_back(conv);
    g.nodes.push_back(relu);
    previous = "z" + id;
  }
  g.outputs.push_back({previous, {}});
  mt::int8::Ranges ranges;
  {
    mt::XnnpackProgram::Options expose;
    expose.expose_values = true;
    mt::XnnpackProgram p(g, {}, expose);
    const auto in = p.input("x");
    for (size_t i = 0; i < in.size(); ++i)
      in.data[i] = float(rng.uniform(0.0, 1.0));
    p.run();
    mt::widen_ranges(p, ranges);
  }
  mt::XnnpackProgram::Options options;
  options.int8 = state.range(1) == 1 ? &ranges : nullptr;
  mt::XnnpackProgram program(g, {}, options);
  for (auto _ : state)
    program.run();
  state.SetLabel(std::string(depthwise ? "depthwise " : "pointwise ") +
                 (state.range(1) == 1 ? "int8" : "fp32"));
}
BENCHMARK(Int8ConvChain)->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMillisecond);

// FrameMean/<height>/<impl>: a frame's mean colour (the detector's fill
// for crops past the image), on a random 640x480, 1280x720 or 1920x1080
// frame: 0 cv::mean, 1 bgr_mean (pipeline/common/channel_mean: the same
// value to the bit).
static void FrameMean(benchmark::State& state) {
  const int h = int(state.range(0)), w = h == 480 ? 640 : h * 16 / 9;
  cv::Mat frame(h, w, CV_8UC3);
  cv::randu(frame, 0, 256);
  const bool ours = state.range(1) == 1;
  for (auto _ : state)
    benchmark::DoNotOptimize(ours ? mt::bgr_mean(frame) : cv::mean(frame));
  state.SetLabel(std::to_string(w) + "x" + std::to_string(h) + (ours ? " bgr_mean" : " cv::mean"));
}
BENCHMARK(FrameMean)->ArgsProduct({{480, 720, 1080}, {0, 1}})->Unit(benchmark::kMillisecond);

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

// The reference's Shi-Tomasi corners on the synthetic scene's frame at the
// work size (256x192), a box masked out as camera motion does: 0, ours
// (pipeline/shi_tomasi); 1, OpenCV's goodFeaturesToTrack. The same corners.
namespace {
// The synthetic scene's first frame at the work size, and a mask with one
// target's box taken out.
std::pair<cv::Mat, cv::Mat> work_image_and_mask() {
  const mt::SyntheticScene scene{mt::SyntheticSceneParams{}};
  cv::Mat grey, work;
  cv::cvtColor(scene.frame(0), grey, cv::COLOR_BGR2GRAY);
  cv::resize(grey, work, cv::Size(256, 192), 0, 0, cv::INTER_AREA);
  cv::Mat mask(work.size(), CV_8U, cv::Scalar(255));
  mask(cv::Rect(80, 60, 60, 50)).setTo(0);
  return {work, mask};
}
} // namespace

static void ShiTomasiOnWorkImage(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto [work, mask] = work_image_and_mask();
  mt::ShiTomasiCorners ours;
  std::vector<cv::Point2f> corners;
  for (auto _ : state) {
    if (state.range(0) == 0)
      ours.detect(work, mask, 100, 0.01, 8, corners);
    else
      cv::goodFeaturesToTrack(work, corners, 100, 0.01, 8, mask);
    benchmark::DoNotOptimize(corners.data());
  }
  state.counters["corners"] = double(corners.size());
}
BENCHMARK(ShiTomasiOnWorkImage)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// ORB on the same work image and mask, as camera motion runs it (100
// keypoints, one level): 0, ours (pipeline/orb_features: our FAST, angles
// and descriptors on OpenCV's blur); 1, OpenCV's detectAndCompute. The same
// features.
static void OrbOnWorkImage(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto [work, mask] = work_image_and_mask();
  mt::OrbFeatures ours(mt::OrbParams{});
  const auto opencv = cv::ORB::create(100, 1.2f, 1, 15, 0, 2, cv::ORB::FAST_SCORE, 15);
  std::vector<cv::KeyPoint> keys;
  cv::Mat desc;
  for (auto _ : state) {
    if (state.range(0) == 0)
      ours.detect_and_compute(work, mask, keys, desc);
    else
      opencv->detectAndCompute(work, mask, keys, desc);
    benchmark::DoNotOptimize(desc.data);
  }
  state.counters["keypoints"] = double(keys.size());
}
BENCHMARK(OrbOnWorkImage)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

namespace {
const char* const kMotionClips[] = {"vot_ball1", "vot_traffic", "davis_dog", "vot_car1",
                                    "otb_crossing"};

// The developer data folder, or "" with the benchmark marked skipped.
std::string developer_data(benchmark::State& state) {
  const std::string data = mt::resolve_data_dir("");
  if (data.empty())
    state.SkipWithError("no developer clips (../shared/data or MOTIONTRACK_DATA)");
  return data;
}

// "<clip> <cols>x<rows>", the label of a benchmark on a clip.
std::string clip_label(const char* clip, const cv::Mat& frame) {
  return std::string(clip) + " " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows);
}
} // namespace

static void StreamMotionOnClip(benchmark::State& state) {
  cv::setNumThreads(1);
  const std::string data = developer_data(state);
  const char* clip = kMotionClips[state.range(0)];
  if (data.empty())
    return;
  mt::eval::Sequence seq = mt::eval::load_sequence(data + "/sequences/" + clip);
  const size_t n = std::min<size_t>(60, seq.frames.size());
  std::vector<cv::Mat> frames;
  std::vector<std::vector<mt::Box>> boxes;
  for (size_t i = 0; i < n; ++i) {
    frames.push_back(seq.load_frame(i));
    const auto& b = seq.truth.begin()->second[i];
    boxes.push_back(b ? std::vector<mt::Box>{*b} : std::vector<mt::Box>{});
  }
  mt::CameraMotionParams p;
  const int mode = int(state.range(1));
  // Each mode sets what it measures whatever the current defaults: 0 and 2-5
  // as first measured, on two ORB levels and with no refit round.
  p.orb_levels = mode == 1 ? p.orb_levels : (mode >= 6 && mode <= 9) ? 1 : 2;
  p.refit_rounds = mode == 1 ? p.refit_rounds : (mode >= 8 && mode <= 10) ? 1 : 0;
  p.exact_area = state.range(1) == 0;
  p.features_on_demand = state.range(1) == 2;
  p.lo_ransac = state.range(1) == 3 || state.range(1) == 5;
  if (state.range(1) == 4 || state.range(1) == 5)
    p.work_width = 160;
  if (mode == 7)
    p.flow_levels = 2;
  if (mode == 8)
    p.corner_level = 1;
  int applied = 0, with_features = 0, total = 0;
  for (auto _ : state) {
    mt::StreamMotion motion(p, true, 3);
    for (size_t i = 0; i < n; ++i) {
      const auto c = motion.correspond(frames[i], boxes[i]);
      const auto est = motion.fit(c, boxes[i]);
      applied += est.applied, with_features += c.feature_matches > 0, ++total;
    }
  }
  state.SetLabel(clip_label(clip, frames[0]));
  state.counters["frame_s"] = benchmark::Counter(
      double(n), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["applied"] = double(applied) / total;
  state.counters["with_orb"] = double(with_features) / total;
}
BENCHMARK(StreamMotionOnClip)
    ->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}})
    ->Unit(benchmark::kMillisecond);

// The grey work image's first step on 60 frames of a developer clip of each
// size (cycled, so each comes from memory as a new frame does): 0, the fused
// grey halving (pipeline/grey_halve); 1, cv::cvtColor then the 2x2
// INTER_AREA halving, the older way. The same pixels.
static void GreyHalvingOnClip(benchmark::State& state) {
  cv::setNumThreads(1);
  const std::string data = developer_data(state);
  if (data.empty())
    return;
  const char* clip = kMotionClips[state.range(0)];
  mt::eval::Sequence seq = mt::eval::load_sequence(data + "/sequences/" + clip);
  std::vector<cv::Mat> frames;
  for (size_t i = 0; i < std::min<size_t>(60, seq.frames.size()); ++i)
    frames.push_back(seq.load_frame(i));
  cv::Mat half;
  size_t i = 0;
  for (auto _ : state) {
    const cv::Mat& frame = frames[i++ % frames.size()];
    if (state.range(1) == 0)
      mt::grey_halved(frame, half);
    else
      mt::grey_halved_by_opencv(frame, half);
    benchmark::DoNotOptimize(half.data);
  }
  state.SetLabel(clip_label(clip, frames[0]));
}
BENCHMARK(GreyHalvingOnClip)->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1}})->Unit(benchmark::kMillisecond);

// How close the estimate comes to a known camera motion: the first frame of
// every developer clip warped by 8 random hand-held-camera homographies
// (rotation and zoom up to 2 %, shift up to 10 px, a little perspective; the
// same set for every configuration), the worst displacement over a 40 px grid
// between where the estimate and the truth send the frame's points, in frame
// pixels. Timed: the estimates alone.
static void CameraMotionOnKnownWarps(benchmark::State& state) {
  cv::setNumThreads(1);
  const std::string data = developer_data(state);
  if (data.empty())
    return;
  std::vector<std::string> clips; // in name order: the same warp for the same frame every run
  for (const auto& entry : std::filesystem::directory_iterator(data + "/sequences"))
    if (entry.is_directory())
      clips.push_back(entry.path().string());
  std::sort(clips.begin(), clips.end());
  std::vector<cv::Mat> firsts;
  for (const std::string& clip : clips)
    firsts.push_back(mt::eval::load_sequence(clip).load_frame(0));
  mt::CameraMotionParams p;
  p.work_width = int(state.range(0));
  p.lo_ransac = state.range(1) == 1;
  // Every configuration set in full, whatever today's defaults.
  p.orb_levels = state.range(1) == 2 || state.range(1) == 3 || state.range(1) == 5 ? 1 : 2;
  p.corner_level = state.range(1) == 3 ? 1 : 0;
  p.refit_rounds = state.range(1) >= 3 ? 1 : 0;
  std::vector<double> errors;
  int applied = 0;
  bool first_pass = true;
  for (auto _ : state) {
    cv::RNG rng(20261220);
    for (const cv::Mat& ref : firsts)
      for (int k = 0; k < 8; ++k) {
        state.PauseTiming();
        const double a = rng.uniform(-0.02, 0.02), z = 1 + rng.uniform(-0.02, 0.02);
        const double tx = rng.uniform(-10.0, 10.0), ty = rng.uniform(-10.0, 10.0);
        const double px = rng.uniform(-2e-5, 2e-5), py = rng.uniform(-2e-5, 2e-5);
        const cv::Matx33d H(z * std::cos(a), -z * std::sin(a), tx, z * std::sin(a), z * std::cos(a),
                            ty, px, py, 1);
        cv::Mat cur;
        cv::warpPerspective(ref, cur, H, ref.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
        mt::CameraMotion motion(p);
        motion.set_reference(ref, {});
        state.ResumeTiming();
        const mt::MotionEstimate est = motion.estimate(cur, {});
        if (!first_pass)
          continue;
        errors.push_back(mt::grid_displacement(est.H, H, ref.size()));
        applied += est.applied;
      }
    first_pass = false;
  }
  std::sort(errors.begin(), errors.end());
  const auto at = [&](double q) { return errors[size_t(q * double(errors.size() - 1))]; };
  state.counters["err_p50_px"] = at(0.5);
  state.counters["err_p90_px"] = at(0.9);
  state.counters["err_max_px"] = errors.back();
  state.counters["applied"] = double(applied) / double(errors.size());
  state.counters["estimate_s"] =
      benchmark::Counter(double(errors.size()), benchmark::Counter::kIsIterationInvariantRate |
                                                    benchmark::Counter::kInvert);
}
BENCHMARK(CameraMotionOnKnownWarps)
    ->ArgsProduct({{256, 192, 160}, {0, 1}})
    ->ArgsProduct({{256}, {2, 3, 4, 5}})
    ->Unit(benchmark::kMillisecond);

static void DecodeClip(benchmark::State& state) {
  namespace fs = std::filesystem;
  const std::string data = developer_data(state);
  if (data.empty())
    return;
  const bool crowd = state.range(0) == 0;
  const std::string folder =
      crowd ? data + "/multi/tud_stadtmitte_a" : data + "/sequences/vot_ball1";
  const fs::path file =
      fs::temp_directory_path() / (std::string("motiontrack-microbench-") +
                                   (crowd ? "tud_stadtmitte_a" : "vot_ball1") + ".mp4");
  constexpr int kFrames = 100;
  if (!fs::exists(file)) {
    const mt::eval::Sequence seq = mt::eval::load_sequence(folder);
    const std::string part = file.string() + ".part.mp4";
    cv::VideoWriter w(part, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), 25,
                      seq.frame_size);
    if (!w.isOpened()) {
      state.SkipWithError("no H.264 writer (FFmpeg without libx264?)");
      return;
    }
    for (size_t i = 0; i < std::min(seq.frames.size(), size_t(kFrames)); ++i)
      w.write(seq.load_frame(i));
    w.release();
    fs::rename(part, file);
  }
  const bool ours = state.range(1) == 0;
  int64_t frames = 0;
  cv::Mat f;
  for (auto _ : state) {
    if (ours) {
      mt::FfmpegVideo video;
      mt::FfmpegVideoOptions o;
      o.uri = file.string();
      std::string error;
      if (!video.open(o, error)) {
        state.SkipWithError(error.c_str());
        return;
      }
      while (video.read(f, error) == mt::VideoRead::Frame)
        ++frames;
    } else {
      cv::VideoCapture cap(file.string(), cv::CAP_FFMPEG);
      while (cap.read(f))
        ++frames;
    }
  }
  state.SetItemsProcessed(frames);
  state.SetLabel(std::string(crowd ? "tud_stadtmitte_a 640x480" : "vot_ball1 1280x720") +
                 (ours ? ", ours, 1 thread" : ", cv::VideoCapture"));
}
BENCHMARK(DecodeClip)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond);

static void MaskInBox(benchmark::State& state) {
  cv::setNumThreads(1);
  cv::Mat img(480, 854, CV_8UC3);
  cv::RNG rng(3);
  rng.fill(img, cv::RNG::UNIFORM, cv::Scalar(0, 80, 0), cv::Scalar(90, 200, 90));
  const int side = int(state.range(1));
  const cv::Point centre(427, 240);
  cv::circle(img, centre, side * 2 / 5, cv::Scalar(30, 30, 230), cv::FILLED);
  const mt::Box box{centre.x - side / 2.0, centre.y - side / 2.0, double(side), double(side)};
  mt::MaskParams p;
  p.method = state.range(0) == 0 ? mt::MaskMethod::Colour : mt::MaskMethod::GrabCut;
  for (auto _ : state)
    benchmark::DoNotOptimize(mt::segment_in_box(img, box, p).data);
  state.SetLabel(mt::mask_method_name(p.method));
}
BENCHMARK(MaskInBox)->ArgsProduct({{0, 1}, {48, 128, 320}})->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
