// motiontrack-mask-eval: region similarity J (mean IoU of masks over the
// frames) of the per-target masks against the DAVIS ground-truth masks, for
// each mask method (colour, grabcut) next to the box-only J (the box filled
// as a mask), on the tracker's own boxes through the live pipeline and, to
// separate segmentation from tracking, on the ground-truth boxes; the cost
// of a mask per target-frame; a bootstrap interval over clips for colour −
// grabcut. --cross-validate chooses the colour method's two smoothing
// parameters by leaving one clip out. Not a test.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "pipeline/common/data_paths.h"
#include "pipeline/eval/sequence.h"
#include "pipeline/live/live_pipeline.h"
#include "pipeline/mask/mask_segmenter.h"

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

// One DAVIS clip, decoded once: frames 2..N with their masks and boxes.
struct Clip {
  std::string name, dir;
  mt::eval::Sequence seq;
  std::vector<cv::Mat> frames, truth_masks; // index i: frame i (0-based); [0] unused
  std::vector<mt::Box> truth_boxes;
  std::vector<std::optional<mt::Box>> tracker_boxes;
  std::vector<cv::Mat> pipeline_masks;
};

Clip load_clip(const fs::path& dir) {
  Clip c;
  c.name = dir.filename().string();
  c.dir = dir.string();
  c.seq = mt::eval::load_sequence(c.dir);
  for (size_t i = 0; i < c.seq.frames.size(); ++i) {
    char file[32];
    std::snprintf(file, sizeof file, "%08zu.png", i + 1);
    c.frames.push_back(c.seq.load_frame(i));
    c.truth_masks.push_back(cv::imread((dir / "masks" / file).string(), cv::IMREAD_GRAYSCALE) >
                            127);
    c.truth_boxes.push_back(*c.seq.truth.at(1)[i]);
  }
  return c;
}

// The tracker's boxes and masks through the live pipeline, as the server runs it.
void track(Clip& c, const mt::DetectorParams& dp, mt::MaskMethod method) {
  mt::StreamParams sp;
  sp.id = c.name;
  sp.source.uri = c.dir;
  sp.masks = true;
  sp.mask_method = method;
  sp.targets.push_back({c.truth_boxes[0], ""});
  mt::LivePipelineParams lp;
  lp.workers = 2;
  mt::LivePipeline p(lp, mt::TrackerParams::variant("full"), dp, {sp});
  auto sink = std::make_shared<MaskSink>();
  p.add_sink(sink);
  p.start();
  p.wait_until_done(600);
  p.stop();
  c.tracker_boxes.assign(c.frames.size(), std::nullopt);
  c.pipeline_masks.assign(c.frames.size(), cv::Mat());
  for (const auto& [k, t] : sink->frames)
    if (k >= 0 && size_t(k) < c.frames.size()) {
      c.tracker_boxes[size_t(k)] = t.result.box;
      c.pipeline_masks[size_t(k)] = t.mask;
    }
}

struct Score {
  double j = 0, j_box = 0, ms = 0;
  int n = 0;
};

// J of a method over a clip's frames 2..N, on the tracker's or the truth's boxes.
Score score(const Clip& c, const mt::MaskParams& mp, bool truth_boxes) {
  Score s;
  double seconds = 0;
  for (size_t i = 1; i < c.frames.size(); ++i) {
    const auto box = truth_boxes ? std::optional(c.truth_boxes[i]) : c.tracker_boxes[i];
    if (!box || c.truth_masks[i].empty())
      continue;
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat m = mt::segment_in_box(c.frames[i], *box, mp);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    s.j += iou(in_frame(m, *box, c.truth_masks[i].size()), c.truth_masks[i]);
    s.j_box += iou(in_frame({}, *box, c.truth_masks[i].size()), c.truth_masks[i]);
    ++s.n;
  }
  if (s.n) {
    s.j /= s.n, s.j_box /= s.n;
    s.ms = 1000 * seconds / s.n;
  }
  return s;
}

// 90 % bootstrap interval of the mean of per-clip differences.
std::pair<double, double> bootstrap(const std::vector<double>& d) {
  std::mt19937 rng(12345);
  std::uniform_int_distribution<size_t> pick(0, d.size() - 1);
  std::vector<double> means;
  for (int r = 0; r < 10000; ++r) {
    double sum = 0;
    for (size_t k = 0; k < d.size(); ++k)
      sum += d[pick(rng)];
    means.push_back(sum / double(d.size()));
  }
  std::sort(means.begin(), means.end());
  return {means[500], means[9499]};
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v)
    s += x;
  return v.empty() ? 0 : s / double(v.size());
}

// Leave one clip out over a grid of the colour method's smoothing (guided
// filter eps) and position prior (spread): each fold's value is the best on
// the other clips; the held-out J is reported per clip.
json cross_validate(const std::vector<Clip>& clips) {
  const std::vector<double> eps = {10, 30, 100, 300, 1000}, spread = {0.2, 0.4, 0.6};
  std::vector<std::vector<double>> j(eps.size() * spread.size()); // [config][clip]
  for (size_t e = 0; e < eps.size(); ++e)
    for (size_t s = 0; s < spread.size(); ++s) {
      mt::MaskParams mp;
      mp.guided_eps = eps[e];
      mp.prior_spread = spread[s];
      for (const Clip& c : clips)
        j[e * spread.size() + s].push_back(score(c, mp, true).j);
    }
  json out = json::array();
  double held_out = 0;
  for (size_t k = 0; k < clips.size(); ++k) {
    size_t best = 0;
    double best_j = -1;
    for (size_t cfg = 0; cfg < j.size(); ++cfg) {
      double sum = 0;
      for (size_t m = 0; m < clips.size(); ++m)
        if (m != k)
          sum += j[cfg][m];
      if (sum > best_j)
        best_j = sum, best = cfg;
    }
    const double e = eps[best / spread.size()], s = spread[best % spread.size()];
    held_out += j[best][k];
    out.push_back({{"held_out", clips[k].name},
                   {"guided_eps", e},
                   {"prior_spread", s},
                   {"J_held_out", j[best][k]}});
    spdlog::info("cv: {} held out: chose eps {} spread {}: J {:.3f}", clips[k].name, e, s,
                 j[best][k]);
  }
  spdlog::info("cv: mean held-out J {:.4f} over {} clips", held_out / double(clips.size()),
               clips.size());
  return out;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"MotionTrack mask evaluation on the DAVIS sequences"};
  std::string data, models, out_json, method = "colour";
  bool cv_only = false;
  app.add_option("--data", data);
  app.add_option("--models", models);
  app.add_option("--json", out_json);
  app.add_option("--method", method, "the pipeline's mask method: colour | grabcut")
      ->check(CLI::IsMember({"colour", "grabcut"}));
  app.add_flag("--cross-validate", cv_only,
               "only choose the colour method's smoothing by leaving one clip out (truth boxes)");
  CLI11_PARSE(app, argc, argv);
  try {
    cv::setNumThreads(1);
    data = mt::resolve_data_dir(data);
    models = mt::resolve_models_dir(models);
    if (data.empty() || models.empty())
      throw std::runtime_error("needs ../shared data and models (--data, --models)");
    std::vector<fs::path> dirs;
    for (const auto& e : fs::directory_iterator(fs::path(data) / "sequences"))
      if (e.path().filename().string().rfind("davis_", 0) == 0)
        dirs.push_back(e.path());
    std::sort(dirs.begin(), dirs.end());
    std::vector<Clip> clips;
    for (const auto& d : dirs)
      clips.push_back(load_clip(d));
    json out;
    if (cv_only) {
      out["cross_validation"] = cross_validate(clips);
    } else {
      mt::DetectorParams dp;
      dp.kind = mt::DetectorKind::NanoTrackV2;
      dp.model_dir = (fs::path(models) / "nanotrack-v2").string();
      const mt::MaskMethod pipeline_method = mt::parse_mask_method(method);
      mt::MaskParams colour, grabcut;
      grabcut.method = mt::MaskMethod::GrabCut;
      std::vector<double> d_tracker, d_truth;
      for (Clip& c : clips) {
        track(c, dp, pipeline_method);
        // The masks below are recomputed on the boxes the pipeline published;
        // its own masks must be the same ones (the server's path).
        int differ = 0, compared = 0;
        const mt::MaskParams& same = pipeline_method == mt::MaskMethod::Colour ? colour : grabcut;
        for (size_t i = 1; i < c.frames.size(); ++i)
          if (c.tracker_boxes[i]) {
            const cv::Mat m = mt::segment_in_box(c.frames[i], *c.tracker_boxes[i], same);
            const cv::Mat& p = c.pipeline_masks[i];
            differ += m.size() != p.size() || (!m.empty() && cv::countNonZero(m != p) > 0);
            ++compared;
          }
        const Score ct = score(c, colour, false), gt = score(c, grabcut, false);
        const Score cb = score(c, colour, true), gb = score(c, grabcut, true);
        d_tracker.push_back(ct.j - gt.j);
        d_truth.push_back(cb.j - gb.j);
        out["sequences"][c.name] = {{"frames", ct.n},
                                    {"pipeline_masks_differing", differ},
                                    {"tracker_boxes",
                                     {{"J_box", ct.j_box},
                                      {"J_colour", ct.j},
                                      {"J_grabcut", gt.j},
                                      {"ms_colour", ct.ms},
                                      {"ms_grabcut", gt.ms}}},
                                    {"truth_boxes",
                                     {{"J_box", cb.j_box},
                                      {"J_colour", cb.j},
                                      {"J_grabcut", gb.j},
                                      {"ms_colour", cb.ms},
                                      {"ms_grabcut", gb.ms}}}};
        spdlog::info("{}: tracker boxes J colour {:.3f} grabcut {:.3f} box {:.3f}; truth boxes "
                     "colour {:.3f} grabcut {:.3f} box {:.3f}; ms colour {:.2f} grabcut {:.1f}; "
                     "{} of {} pipeline masks differ",
                     c.name, ct.j, gt.j, ct.j_box, cb.j, gb.j, cb.j_box, cb.ms, gb.ms, differ,
                     compared);
        if (differ)
          spdlog::warn("{}: the pipeline's masks are not the ones recomputed here", c.name);
      }
      const auto [tl, th] = bootstrap(d_tracker);
      const auto [bl, bh] = bootstrap(d_truth);
      out["colour_minus_grabcut"] = {
          {"tracker_boxes", {{"mean", mean(d_tracker)}, {"ci90", {tl, th}}}},
          {"truth_boxes", {{"mean", mean(d_truth)}, {"ci90", {bl, bh}}}}};
      spdlog::info("colour - grabcut J: tracker boxes {:+.4f} [{:+.4f}, {:+.4f}]; truth boxes "
                   "{:+.4f} [{:+.4f}, {:+.4f}] (90 % bootstrap over {} clips)",
                   mean(d_tracker), tl, th, mean(d_truth), bl, bh, clips.size());
    }
    if (!out_json.empty())
      std::ofstream(out_json) << out.dump(2) << "\n";
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
