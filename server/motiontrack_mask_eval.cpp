// motiontrack-mask-eval: region similarity J (mean IoU of masks over the
// frames) of the per-target masks against the DAVIS ground-truth masks,
// next to the box-only J (the box filled as a mask), for the tracker's own
// boxes through the live pipeline and, to separate segmentation from
// tracking, for the ground-truth boxes. Not a test.
#include <filesystem>
#include <fstream>
#include <mutex>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "pipeline/data_paths.h"
#include "pipeline/eval/sequence.h"
#include "pipeline/live/live_pipeline.h"
#include "pipeline/mask_segmenter.h"

namespace mt = motiontrack;
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

class MaskSink final : public mt::TrackSink {
public:
  void on_frame(const mt::FrameTracks& f) override {
    std::lock_guard lock(mu);
    if (!f.tracks.empty())
      frames[f.sequence] = f.tracks[0];
  }
  std::mutex mu;
  std::map<int64_t, mt::TrackRecord> frames;
};

// The mask placed in a frame-sized image.
cv::Mat in_frame(const cv::Mat& mask, const mt::Box& box, cv::Size size) {
  cv::Mat out(size, CV_8U, cv::Scalar(0));
  const cv::Rect r = mt::mask_rect(box), vis = r & cv::Rect({}, size);
  if (mask.empty()) // box only: the box filled
    out(vis).setTo(255);
  else if (!vis.empty())
    mask(vis - r.tl()).copyTo(out(vis));
  return out;
}

double iou(const cv::Mat& a, const cv::Mat& b) {
  const double inter = cv::countNonZero(a & b), uni = cv::countNonZero(a | b);
  return uni > 0 ? inter / uni : 1.0;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"MotionTrack mask evaluation on the DAVIS sequences"};
  std::string data, models, out_json;
  app.add_option("--data", data);
  app.add_option("--models", models);
  app.add_option("--json", out_json);
  CLI11_PARSE(app, argc, argv);
  try {
    cv::setNumThreads(1);
    data = mt::resolve_data_dir(data);
    models = mt::resolve_models_dir(models);
    if (data.empty() || models.empty())
      throw std::runtime_error("needs ../shared data and models (--data, --models)");
    mt::DetectorParams dp;
    dp.kind = mt::DetectorKind::NanoTrackV2;
    dp.model_dir = (fs::path(models) / "nanotrack-v2").string();
    json out;
    for (const auto& e : fs::directory_iterator(fs::path(data) / "sequences")) {
      const std::string name = e.path().filename().string();
      if (name.rfind("davis_", 0) != 0)
        continue;
      const auto seq = mt::eval::load_sequence(e.path().string());
      mt::StreamParams sp;
      sp.id = name;
      sp.source.uri = e.path().string();
      sp.masks = true;
      sp.targets.push_back({*seq.truth.at(1)[0], ""});
      mt::LivePipelineParams lp;
      lp.workers = 2;
      mt::LivePipeline p(lp, mt::TrackerParams::variant("full"), dp, {sp});
      auto sink = std::make_shared<MaskSink>();
      p.add_sink(sink);
      p.start();
      p.wait_until_done(600);
      p.stop();
      double j_mask = 0, j_box = 0, j_gt_mask = 0, j_gt_box = 0;
      int n = 0, with_mask = 0;
      for (size_t i = 1; i < seq.frames.size(); ++i) {
        char file[32];
        std::snprintf(file, sizeof file, "%08zu.png", i + 1);
        const cv::Mat gt =
            cv::imread((e.path() / "masks" / file).string(), cv::IMREAD_GRAYSCALE) > 127;
        const auto it = sink->frames.find(int64_t(i));
        if (gt.empty() || it == sink->frames.end())
          continue;
        const mt::TrackRecord& t = it->second;
        with_mask += !t.mask.empty();
        j_mask += iou(in_frame(t.mask, t.result.box, gt.size()), gt);
        j_box += iou(in_frame({}, t.result.box, gt.size()), gt);
        const mt::Box gb = *seq.truth.at(1)[i];
        const cv::Mat frame = seq.load_frame(i);
        j_gt_mask += iou(in_frame(mt::segment_in_box(frame, gb), gb, gt.size()), gt);
        j_gt_box += iou(in_frame({}, gb, gt.size()), gt);
        ++n;
      }
      out[name] = {{"frames", n},
                   {"frames_with_mask", with_mask},
                   {"J_mask", j_mask / n},
                   {"J_box", j_box / n},
                   {"J_mask_on_truth_box", j_gt_mask / n},
                   {"J_box_truth", j_gt_box / n}};
      spdlog::info("{}: tracker boxes: J mask {:.3f} vs box {:.3f} ({} of {} frames with a mask); "
                   "ground-truth boxes: J mask {:.3f} vs box {:.3f}",
                   name, j_mask / n, j_box / n, with_mask, n, j_gt_mask / n, j_gt_box / n);
    }
    if (!out_json.empty())
      std::ofstream(out_json) << out.dump(2) << "\n";
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
