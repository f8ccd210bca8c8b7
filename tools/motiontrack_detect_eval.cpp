// motiontrack-detect-eval: the object detector (YOLOX-nano) on every
// annotated frame of multi-target sequence folders, scored against their
// ground truth: recall and precision of one class at IoU 0.5, and the
// detector's time per frame. Not a test: it prints and writes what it
// measured.
//
// Matching, per frame: detections of the class and truth boxes paired
// greedily by IoU, best first, each used once; a pair at IoU >= --iou is a
// hit. A detection of the class left unpaired is a false positive, a truth
// box left unpaired a miss. (A crowd clip's ground truth may leave out
// people far away or hidden; a detection of one counts against precision.)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <spdlog/spdlog.h>

#include "pipeline/common/data_paths.h"
#include "pipeline/detect/object_detector.h"
#include "pipeline/eval/sequence.h"

namespace mt = motiontrack;
namespace fs = std::filesystem;

namespace {

struct Counts {
  long truth = 0, hits = 0, false_positives = 0, frames = 0;
  std::vector<double> ms; // the detector's time per frame

  double recall() const { return truth ? double(hits) / double(truth) : 0.0; }
  double precision() const {
    return hits + false_positives ? double(hits) / double(hits + false_positives) : 0.0;
  }
  void merge(const Counts& o) {
    truth += o.truth, hits += o.hits, false_positives += o.false_positives, frames += o.frames;
    ms.insert(ms.end(), o.ms.begin(), o.ms.end());
  }
};

double median(std::vector<double> v) {
  if (v.empty())
    return 0;
  std::nth_element(v.begin(), v.begin() + ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// One frame's detections of the class against its truth boxes.
void score_frame(const std::vector<mt::Box>& found, const std::vector<mt::Box>& truth,
                 double min_iou, Counts& c) {
  struct Pair {
    double iou;
    size_t found, truth;
  };
  std::vector<Pair> pairs;
  for (size_t i = 0; i < found.size(); ++i)
    for (size_t j = 0; j < truth.size(); ++j)
      if (const double o = mt::iou(found[i], truth[j]); o >= min_iou)
        pairs.push_back({o, i, j});
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.iou > b.iou; });
  std::vector<bool> found_used(found.size()), truth_used(truth.size());
  long hits = 0;
  for (const Pair& p : pairs)
    if (!found_used[p.found] && !truth_used[p.truth]) {
      found_used[p.found] = truth_used[p.truth] = true;
      ++hits;
    }
  c.truth += long(truth.size());
  c.hits += hits;
  c.false_positives += long(found.size()) - hits;
  ++c.frames;
}

Counts score_sequence(const mt::eval::Sequence& seq, mt::ObjectDetector& detector, int class_id,
                      double min_iou, int stride) {
  Counts c;
  for (size_t f = 0; f < seq.frames.size(); f += size_t(stride)) {
    std::vector<mt::Box> truth;
    for (const auto& [id, boxes] : seq.truth)
      if (f < boxes.size() && boxes[f])
        truth.push_back(*boxes[f]);
    if (truth.empty())
      continue; // an unannotated frame says nothing of misses or false positives
    const cv::Mat frame = seq.load_frame(f);
    const auto t0 = std::chrono::steady_clock::now();
    const auto detections = detector.detect(frame);
    c.ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    std::vector<mt::Box> found;
    for (const mt::ObjectDetection& d : detections)
      if (d.class_id == class_id)
        found.push_back(d.box);
    score_frame(found, truth, min_iou, c);
  }
  return c;
}

nlohmann::json to_json(const Counts& c) {
  return {{"frames", c.frames},
          {"truth_boxes", c.truth},
          {"hits", c.hits},
          {"false_positives", c.false_positives},
          {"recall", c.recall()},
          {"precision", c.precision()},
          {"ms_per_frame_median", median(c.ms)}};
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"MotionTrack object detector against multi-target ground truth"};
  std::vector<std::string> dirs;
  std::string models, backend = "auto", class_name = "person", json_file;
  float min_score = 0.3f;
  double min_iou = 0.5;
  int stride = 1;
  app.add_option("sequences", dirs, "multi-target sequence folders (MOT gt.txt)")->required();
  app.add_option("--models", models,
                 "models folder holding yolox-nano/ (default: the repository's)");
  app.add_option("--backend", backend, "auto | xnnpack | opencv")->capture_default_str();
  app.add_option("--class", class_name, "the class scored")->capture_default_str();
  app.add_option("--min-score", min_score, "detections of at least this score")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--iou", min_iou, "a hit's least IoU")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  app.add_option("--stride", stride, "every stride-th frame")->check(CLI::Range(1, 1000));
  app.add_option("--json", json_file, "write the results here");
  CLI11_PARSE(app, argc, argv);
  try {
    cv::setNumThreads(1);
    const std::string dir = mt::resolve_models_dir(models);
    if (dir.empty())
      throw std::runtime_error("no models folder (--models or MOTIONTRACK_MODELS)");
    mt::ObjectDetectorParams p;
    p.model_dir = (fs::path(dir) / "yolox-nano").string();
    p.backend = backend;
    p.min_score = min_score;
    const auto detector = mt::ObjectDetector::create(p);
    const int class_id = detector->class_id(class_name);
    if (class_id < 0)
      throw std::runtime_error("--class: '" + class_name + "' is not one of the model's classes");
    nlohmann::json out = {{"backend", detector->backend()},
                          {"class", class_name},
                          {"min_score", min_score},
                          {"iou", min_iou},
                          {"stride", stride}};
    std::printf("%-20s %7s %7s %7s %7s %8s %9s %8s\n", "sequence", "frames", "truth", "hits", "fp",
                "recall", "precision", "ms/frame");
    Counts total;
    for (const std::string& d : dirs) {
      const mt::eval::Sequence seq = mt::eval::load_sequence(d);
      const Counts c = score_sequence(seq, *detector, class_id, min_iou, stride);
      std::printf("%-20s %7ld %7ld %7ld %7ld %8.3f %9.3f %8.2f\n", seq.name.c_str(), c.frames,
                  c.truth, c.hits, c.false_positives, c.recall(), c.precision(), median(c.ms));
      out["sequences"][seq.name] = to_json(c);
      total.merge(c);
    }
    std::printf("%-20s %7ld %7ld %7ld %7ld %8.3f %9.3f %8.2f\n", "all", total.frames, total.truth,
                total.hits, total.false_positives, total.recall(), total.precision(),
                median(total.ms));
    out["all"] = to_json(total);
    if (!json_file.empty()) {
      std::ofstream f(json_file);
      f << out.dump(2) << "\n";
      f.close();
      if (!f)
        throw std::runtime_error("writing " + json_file + " failed");
    }
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
