// motiontrack-eval: runs trackers over sequence folders under the VOT
// supervised protocol and reports accuracy, failures, EAO and the paper's
// motion metrics, every variant side by side in one run. With no folder it
// runs on the built-in synthetic scene, so it works on any machine.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>

#include <CLI/CLI.hpp>
#include <opencv2/core/utility.hpp>
#include <spdlog/spdlog.h>

#include "pipeline/data_paths.h"
#include "pipeline/eval/plot.h"
#include "pipeline/eval/protocol.h"
#include "pipeline/eval/replay.h"
#include "pipeline/eval/sequence.h"
#include "pipeline/model_files.h"

namespace mt = motiontrack;
namespace ev = motiontrack::eval;

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, sep);)
    if (!item.empty())
      out.push_back(item);
  return out;
}

struct Options {
  std::vector<std::string> dirs;
  std::string variants = "baseline,full";
  int stride = 1;
  double init_jitter = 0;
  unsigned jitter_seed = 1;
  std::string detector; // empty: nanotrack-v2 when models are found, else ncc
  std::string models, backend = "auto";
  std::string json_file, trace_file, plot_file, plot_sequence, plot_variant = "full";
  int threads = 1;
  int repeat = 1;
  int replicates = 1; // runs scored per variant: the first plus jittered replicates
  bool quiet = false, per_sequence = false;
  bool live = false;
  int workers = 1;
  std::string export_mot;
  int synthetic_targets = 3, synthetic_frames = 150;
  mt::TrackerParams tracker;
};

void add_method_options(CLI::App& app, mt::TrackerParams& p) {
  auto* g = "Method parameters";
  app.add_option("--reference-interval", p.reference_interval, "n: frames per reference slice")
      ->check(CLI::PositiveNumber)
      ->group(g)
      ->capture_default_str();
  app.add_option("--theta-d", p.theta_d, "θd: Kalman update only above this confidence")
      ->check(CLI::Range(0.0, 1.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--theta-v", p.region.theta_v, "θv: speed (px/processed frame) where k = 2")
      ->check(CLI::NonNegativeNumber)
      ->group(g)
      ->capture_default_str();
  app.add_option("--region-sigmas", p.region_sigmas, "ASR half-width in predicted-centre std devs")
      ->check(CLI::NonNegativeNumber)
      ->group(g)
      ->capture_default_str();
  app.add_option("--min-window-scale", p.min_window_scale,
                 "ASR window never narrower than this fraction of the standard one")
      ->check(CLI::Range(0.0, 3.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--max-crop-growth", p.max_crop_growth, "ASR may widen the crop up to this factor")
      ->check(CLI::Range(1.0, 4.0))
      ->group(g)
      ->capture_default_str();
  app.add_flag("--mix-static,!--no-mix-static", p.mix_static,
               "mix the prediction with 'stays put in the image', by recent error")
      ->group(g);
  app.add_option("--mix-memory", p.mix_memory,
                 "weight of the newest error in the mixing's running mean")
      ->check(CLI::Range(0.01, 1.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--mix-power", p.mix_power,
                 "hypothesis weight 1/error^power (1: inverse variance)")
      ->check(CLI::Range(0.0, 16.0))
      ->group(g)
      ->capture_default_str();
  app.add_flag("--predict-scale,!--no-predict-scale", p.predict_scale,
               "with MP, grow the size prior at the target's recent growth rate")
      ->group(g);
  app.add_option("--scale-alpha", p.scale_alpha, "scale filter: side gain")
      ->check(CLI::Range(0.0, 1.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--scale-beta", p.scale_beta, "scale filter: growth-rate gain")
      ->check(CLI::Range(0.0, 1.0))
      ->group(g)
      ->capture_default_str();
  app.add_flag("--predict-size,!--no-predict-size", p.predict_size,
               "size prior from the Kalman state through H (default: the last output's size)")
      ->group(g);
  app.add_flag("--avoid-others,!--no-avoid-others", p.avoid_other_targets,
               "with MP, a candidate inside another target's prediction is discounted")
      ->group(g);
  app.add_flag("--second-search,!--no-second-search", p.second_search,
               "where the planned search strays from the last output, run the plain one too")
      ->group(g);
  app.add_option(
         "--second-search-gap", p.second_search_gap,
         "second search when the search centre is this many target sides from the last output")
      ->check(CLI::Range(0.0, 100.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--second-search-overlap", p.second_search_overlap,
                 "the second search's answer counts as another object below this overlap")
      ->check(CLI::Range(0.0, 1.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--predict-min-shift", p.predict_min_shift,
                 "the search follows the prediction only beyond this many target sides")
      ->check(CLI::Range(0.0, 100.0))
      ->group(g)
      ->capture_default_str();
  app.add_flag("--lost-and-found,!--no-lost-and-found", p.lost_and_found,
               "a coasting target is searched for wider, then across the frame")
      ->group(g);
  app.add_option("--lost-crop-growth", p.lost_crop_growth,
                 "lost and found: the wider search's crop, × the standard one")
      ->check(CLI::Range(1.0, 4.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--lost-scan-after", p.lost_scan_after,
                 "lost and found: frames of coasting before the frame is scanned")
      ->check(CLI::NonNegativeNumber)
      ->group(g)
      ->capture_default_str();
  app.add_option("--lost-scan-tiles", p.lost_scan_tiles,
                 "lost and found: standard crops of the frame scanned per frame")
      ->check(CLI::Range(0, 64))
      ->group(g)
      ->capture_default_str();
  app.add_option("--reacquire-score", p.reacquire_score,
                 "lost and found: a found answer must score above this")
      ->check(CLI::Range(0.0, 1.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--merge-overlap", p.merge_overlap,
                 "two tracks on one object: the overlap of their outputs")
      ->check(CLI::Range(0.0, 1.0))
      ->group(g)
      ->capture_default_str();
  app.add_option(
         "--merge-after", p.merge_after,
         "two tracks on one object: frames of overlap before the younger is lost (0: never)")
      ->check(CLI::NonNegativeNumber)
      ->group(g)
      ->capture_default_str();
  app.add_flag("--output-posterior,!--output-detection", p.output_posterior,
               "output the Kalman posterior instead of the detection")
      ->group(g);
  app.add_option("--q-accel", p.kalman.q_accel, "Kalman Q: acceleration std (× target scale)")
      ->check(CLI::NonNegativeNumber)
      ->group(g)
      ->capture_default_str();
  app.add_option("--q-size", p.kalman.q_size, "Kalman Q: size random-walk std (× side)")
      ->check(CLI::NonNegativeNumber)
      ->group(g)
      ->capture_default_str();
  app.add_option("--r-pos", p.kalman.r_pos, "Kalman R: centre std (× target scale)")
      ->check(CLI::PositiveNumber)
      ->group(g)
      ->capture_default_str();
  app.add_option("--r-size", p.kalman.r_size, "Kalman R: size std (× side)")
      ->check(CLI::PositiveNumber)
      ->group(g)
      ->capture_default_str();
  app.add_option("--init-vel", p.kalman.init_vel, "Kalman: initial velocity std (× target scale)")
      ->check(CLI::NonNegativeNumber)
      ->group(g)
      ->capture_default_str();
  app.add_option("--velocity-damping", p.kalman.velocity_damping,
                 "Kalman: velocity kept per frame interval (1 = constant velocity)")
      ->check(CLI::Range(0.0, 1.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--motion-width", p.motion.work_width, "camera motion: working image width")
      ->check(CLI::Range(64, 4096))
      ->group(g)
      ->capture_default_str();
  app.add_option("--orb-levels", p.motion.orb_levels, "camera motion: ORB pyramid levels")
      ->check(CLI::Range(1, 8))
      ->group(g)
      ->capture_default_str();
  app.add_option("--orb-features", p.motion.orb_features, "camera motion: ORB keypoints per frame")
      ->check(CLI::Range(8, 100000))
      ->group(g)
      ->capture_default_str();
  app.add_option("--flow-levels", p.motion.flow_levels, "camera motion: LK pyramid levels")
      ->check(CLI::Range(1, 8))
      ->group(g)
      ->capture_default_str();
  app.add_option("--corner-level", p.motion.corner_level,
                 "camera motion: the pyramid level of the reference's corners (0: the work image)")
      ->check(CLI::Range(0, 3))
      ->group(g)
      ->capture_default_str();
  app.add_option("--refit-rounds", p.motion.refit_rounds,
                 "camera motion: rounds of refitting H on the flow vectors its refit explains")
      ->check(CLI::Range(0, 10))
      ->group(g)
      ->capture_default_str();
  app.add_option("--flow-corners", p.motion.flow_corners,
                 "camera motion: the reference's corners followed by LK")
      ->check(CLI::Range(8, 100000))
      ->group(g)
      ->capture_default_str();
  app.add_flag("--motion-features,!--no-motion-features", p.motion.use_features,
               "camera motion: use ORB matches")
      ->group(g);
  app.add_flag("--motion-flow,!--no-motion-flow", p.motion.use_flow,
               "camera motion: use LK flow vectors")
      ->group(g);
  app.add_flag("--features-on-demand,!--features-every-frame", p.motion.features_on_demand,
               "camera motion: ORB only when LK alone does not fit, or on every frame (default)")
      ->group(g);
  app.add_flag("--lo-ransac,!--rho", p.motion.lo_ransac,
               "camera motion: robust fit by LO-RANSAC (OpenCV's USAC) or by RHO (default)")
      ->group(g);
  app.add_flag("--exact-area,!--halving-downscale", p.motion.exact_area,
               "camera motion: downscale with one INTER_AREA resize, or by halvings (default)")
      ->group(g);
  app.add_option(
         "--static-ratio", p.motion.static_ratio,
         "camera motion: H = I when the identity explains this fraction of H's inliers (0: never)")
      ->check(CLI::Range(0.0, 1.0))
      ->group(g)
      ->capture_default_str();
  app.add_option("--max-outlier-ratio", p.motion.max_outlier_ratio,
                 "camera motion: RANSAC outlier ratio above which H is not applied")
      ->check(CLI::Range(0.0, 1.0))
      ->group(g)
      ->capture_default_str();
}

void print_table(const nlohmann::json& variants, const std::vector<std::string>& order) {
  std::printf("%-10s %7s %5s %7s %6s %6s %8s %8s %9s %8s %7s %7s\n", "variant", "frames", "fail",
              "fail/100", "acc", "eao", "pos_err", "out_err", "zero_vel", "vel_err", "vel_cos",
              "fps");
  for (const auto& name : order) {
    const auto& s = variants.at(name).at("summary");
    std::printf("%-10s %7ld %5ld %8.2f %6.3f %6.3f %8.2f %8.2f %9.2f %8.2f %7.3f %7.1f\n",
                name.c_str(), s["frames"].get<long>(), s["failures"].get<long>(),
                s["failures_per_100"].get<double>(), s["accuracy"].get<double>(),
                s["eao"].get<double>(), s["pos_err"].get<double>(), s["out_err"].get<double>(),
                s["pos_err_zero_velocity"].get<double>(), s["vel_err"].get<double>(),
                s["vel_cos"].get<double>(), s["fps"].get<double>());
  }
}

// The first run's figures and those of replicates 1..N−1: the same run with
// every (re)initialisation box moved by up to --init-jitter px (0.01 when
// none is given), seeds --jitter-seed + k. How far one clip's figures move
// under a sub-pixel change is how chaotic the variant is there.
nlohmann::json replicate_figures(const ev::Sequence& seq, const ev::Metrics& first,
                                 const Options& o, const ev::ProtocolOptions& po,
                                 const std::function<std::unique_ptr<ev::EvalTracker>()>& make) {
  std::vector<double> accuracy{first.sequence_accuracy.value()};
  std::vector<long> failures{first.failures};
  for (int k = 1; k < o.replicates; ++k) {
    ev::ProtocolOptions pk = po;
    pk.init_jitter = po.init_jitter > 0 ? po.init_jitter : 0.01;
    pk.jitter_seed = po.jitter_seed + unsigned(k);
    const auto tracker = make();
    const ev::SequenceResult r = ev::run_sequence(seq, *tracker, pk);
    accuracy.push_back(r.total.sequence_accuracy.value());
    failures.push_back(r.total.failures);
  }
  const auto [alo, ahi] = std::minmax_element(accuracy.begin(), accuracy.end());
  const auto [flo, fhi] = std::minmax_element(failures.begin(), failures.end());
  return {{"accuracy", accuracy},
          {"failures", failures},
          {"accuracy_range", *ahi - *alo},
          {"failures_range", *fhi - *flo}};
}

// Over a variant's clips (per-target rows of a MOT clip left out): the mean
// and largest per-clip range of accuracy and failures across replicates,
// and the means over replicates of the clip-averaged figures.
nlohmann::json stability_summary(const nlohmann::json& variant) {
  double acc_range = 0, acc_range_max = 0, fail_range = 0, acc = 0, fail = 0;
  int clips = 0;
  for (const auto& [name, seq] : variant.at("sequences").items()) {
    if (!seq.contains("replicates"))
      continue;
    const auto& r = seq["replicates"];
    acc_range += r["accuracy_range"].get<double>();
    acc_range_max = std::max(acc_range_max, r["accuracy_range"].get<double>());
    fail_range += r["failures_range"].get<double>();
    const auto& a = r["accuracy"];
    const auto& f = r["failures"];
    double sa = 0, sf = 0;
    for (size_t k = 0; k < a.size(); ++k)
      sa += a[k].get<double>(), sf += f[k].get<double>();
    acc += sa / double(a.size());
    fail += sf / double(f.size());
    ++clips;
  }
  const double n = std::max(1, clips);
  return {{"clips", clips},
          {"accuracy_range_mean", acc_range / n},
          {"accuracy_range_max", acc_range_max},
          {"failures_range_mean", fail_range / n},
          {"accuracy_mean", acc / n},
          {"failures_total_mean", fail}};
}

void print_stability(const nlohmann::json& variants, const std::vector<std::string>& order) {
  std::printf("\nreplicates: per-clip spread (max - min over runs)\n");
  std::printf("%-10s %6s %10s %10s %10s %9s %9s\n", "variant", "clips", "acc_range", "acc_max",
              "fail_range", "acc_mean", "fail_mean");
  for (const auto& name : order) {
    const auto& s = variants.at(name).at("summary").at("stability");
    std::printf("%-10s %6d %10.4f %10.4f %10.2f %9.4f %9.2f\n", name.c_str(), s["clips"].get<int>(),
                s["accuracy_range_mean"].get<double>(), s["accuracy_range_max"].get<double>(),
                s["failures_range_mean"].get<double>(), s["accuracy_mean"].get<double>(),
                s["failures_total_mean"].get<double>());
  }
}

// --live: each sequence through the real LivePipeline and through the
// evaluator's path, targets of the first frame, no re-initialisation; the
// one-pass scores of both and how far apart their boxes are.
int run_live(const Options& o, const std::vector<ev::Sequence>& seqs, const mt::DetectorParams& dp,
             const std::vector<std::string>& variants) {
  nlohmann::json out = {
      {"mode", "live"}, {"workers", o.workers}, {"variants", nlohmann::json::object()}};
  std::printf("%-22s %-9s %7s %9s %9s %7s %7s %10s %9s\n", "sequence", "variant", "frames",
              "iou_live", "iou_eval", "zero_l", "zero_e", "max_diff", "mismatch");
  bool agree = true;
  // One network for the evaluator's path, loaded once (the live path loads
  // its own per worker, as the server does).
  const std::shared_ptr<mt::Detector> offline_detector = mt::Detector::create(dp);
  for (const auto& v : variants) {
    if (v == "csrt" || v == "kcf")
      throw std::runtime_error("--live runs MotionTrack's variants only, not " + v);
    const mt::TrackerParams tp = mt::TrackerParams::variant(v, o.tracker);
    for (const auto& seq : seqs) {
      const ev::Replay live = ev::replay_live(seq, tp, dp, o.workers);
      const ev::Replay offline = ev::replay_offline(seq, tp, offline_detector);
      const ev::ReplayScore sl = ev::score_replay(seq, live), so = ev::score_replay(seq, offline);
      const ev::ReplayDiff d = ev::compare_replays(live, offline);
      agree = agree && d.mismatched == 0 && d.max_px <= 1e-3;
      std::printf("%-22s %-9s %7ld %9.4f %9.4f %7ld %7ld %10.2e %9ld\n", seq.name.c_str(),
                  v.c_str(), sl.target_frames, sl.mean_iou, so.mean_iou, sl.zero_overlap,
                  so.zero_overlap, d.max_px, d.mismatched);
      out["variants"][v][seq.name] = {
          {"target_frames", sl.target_frames},        {"mean_iou_live", sl.mean_iou},
          {"mean_iou_offline", so.mean_iou},          {"zero_overlap_live", sl.zero_overlap},
          {"zero_overlap_offline", so.zero_overlap},  {"max_box_diff_px", d.max_px},
          {"mismatched_target_frames", d.mismatched}, {"seconds_live", live.seconds},
          {"seconds_offline", offline.seconds}};
    }
  }
  out["paths_agree"] = agree;
  std::printf("live and offline paths %s\n", agree ? "agree (every box within 1e-3 px)" : "DIFFER");
  if (!o.json_file.empty()) {
    std::ofstream f(o.json_file);
    if (!f)
      throw std::runtime_error("cannot write " + o.json_file);
    f << out.dump(2) << "\n";
  }
  return agree ? 0 : 3;
}

// --export-mot DIR: each sequence tracked in one pass from its first-frame
// targets (the server's view, no re-initialisation), written as MOTChallenge
// files DIR/<variant>/<sequence>.txt, with the ground truth in
// DIR/gt/<sequence>.txt, so that TrackEval or py-motmetrics score them.
int export_mot(const Options& o, const std::vector<ev::Sequence>& seqs,
               const std::shared_ptr<mt::Detector>& detector,
               const std::vector<std::string>& variants) {
  namespace fs = std::filesystem;
  const auto write = [](const fs::path& file, const auto& each_line) {
    fs::create_directories(file.parent_path());
    std::ofstream f(file);
    if (!f)
      throw std::runtime_error("cannot write " + file.string());
    each_line(f);
    spdlog::info("wrote {}", file.string());
  };
  for (const ev::Sequence& seq : seqs) {
    write(fs::path(o.export_mot) / "gt" / (seq.name + ".txt"), [&](std::ofstream& f) {
      for (size_t i = 0; i < seq.frames.size(); ++i)
        for (const auto& [id, track] : seq.truth)
          if (i < track.size() && track[i])
            f << ev::mot_line(int(i) + 1, id, *track[i], 1.0) << '\n';
    });
    for (const auto& v : variants) {
      if (v == "csrt" || v == "kcf")
        throw std::runtime_error("--export-mot writes MotionTrack's variants only, not " + v);
      const ev::Replay r =
          ev::replay_offline(seq, mt::TrackerParams::variant(v, o.tracker), detector);
      write(fs::path(o.export_mot) / v / (seq.name + ".txt"), [&](std::ofstream& f) {
        for (size_t i = 0; i < r.boxes.size(); ++i)
          for (const auto& [id, box] : r.boxes[i])
            f << ev::mot_line(int(i) + 1, id, box, 1.0) << '\n';
      });
    }
  }
  return 0;
}

int run(const Options& o) {
  cv::setNumThreads(o.threads);
  const std::string models = mt::resolve_models_dir(o.models);
  std::string detector_name = o.detector;
  if (detector_name.empty()) {
    const bool found =
        !models.empty() && mt::has_nanotrack_model(std::filesystem::path(models) / "nanotrack-v2");
    detector_name = found ? "nanotrack-v2" : "ncc";
    spdlog::info("detector: {} ({})", detector_name,
                 found ? "NanoTrack models found in " + models
                       : "no NanoTrack models found (--models, MOTIONTRACK_MODELS or the "
                         "repository's models/); "
                         "using the model-free NCC detector");
  } else {
    spdlog::info("detector: {} (chosen by --detector)", detector_name);
  }
  mt::DetectorParams dp;
  dp.kind = mt::parse_detector_kind(detector_name);
  dp.backend = o.backend;
  if (dp.kind != mt::DetectorKind::Ncc) {
    if (models.empty())
      throw std::runtime_error("--detector " + detector_name +
                               " needs the models folder (--models or MOTIONTRACK_MODELS)");
    dp.model_dir = (std::filesystem::path(models) / detector_name).string();
    std::string why;
    dp.backend = mt::resolve_detector_backend(dp, &why); // one backend for every detector made
    spdlog::info("backend: {}{}", dp.backend, why.empty() ? "" : " (" + why + ")");
  }

  const auto variants = split(o.variants, ',');
  if (variants.empty())
    throw std::runtime_error("--variants is empty");
  for (const auto& v : variants)
    if (v != "csrt" && v != "kcf")
      (void)mt::TrackerParams::variant(v); // validate names up front

  std::vector<ev::Sequence> seqs;
  if (o.dirs.empty()) {
    const auto cache = std::filesystem::temp_directory_path() /
                       ("motiontrack-synthetic-" + std::to_string(o.synthetic_targets) + "x" +
                        std::to_string(o.synthetic_frames));
    spdlog::info("no sequence folders given: using the built-in synthetic scene ({} targets, {} "
                 "frames, camera shake), rendered to {}",
                 o.synthetic_targets, o.synthetic_frames, cache.string());
    seqs.push_back(
        ev::synthetic_sequence(cache.string(), o.synthetic_targets, o.synthetic_frames, 7));
  } else {
    for (const auto& d : o.dirs)
      seqs.push_back(ev::load_sequence(d));
  }

  if (o.live)
    return run_live(o, seqs, dp, variants);
  std::shared_ptr<mt::Detector> detector = mt::Detector::create(dp);
  if (!o.export_mot.empty())
    return export_mot(o, seqs, detector, variants);
  nlohmann::json out = {{"stride", o.stride},           {"init_jitter", o.init_jitter},
                        {"jitter_seed", o.jitter_seed}, {"backend", dp.backend},
                        {"detector", detector_name},    {"variants", nlohmann::json::object()}};
  std::map<std::string, ev::Metrics> totals;
  std::map<std::string, std::vector<double>> run_seconds; // per variant, per repeat
  std::vector<ev::TracePoint> plot_trace;
  std::string plot_seq = o.plot_sequence.empty() ? seqs.front().name : o.plot_sequence;
  const bool tty = isatty(STDERR_FILENO);
  std::ofstream trace;
  if (!o.trace_file.empty()) {
    trace.open(o.trace_file);
    if (!trace)
      throw std::runtime_error("cannot write " + o.trace_file);
    trace
        << "sequence,variant,frame,target,gt_x,gt_y,gt_w,gt_h,x,y,w,h,pred_cx,pred_cy,confidence\n";
  }
  ev::ProtocolOptions po;
  po.stride = o.stride;
  po.init_jitter = o.init_jitter;
  po.jitter_seed = o.jitter_seed;

  const auto make_tracker = [&](const std::string& v) {
    return (v == "csrt" || v == "kcf")
               ? ev::make_opencv_tracker(v)
               : ev::make_motiontrack(mt::TrackerParams::variant(v, o.tracker), detector);
  };
  for (size_t si = 0; si < seqs.size(); ++si) {
    ev::Sequence& seq = seqs[si];
    seq.preload(o.stride);
    // Repeats interleave the variants, so that whatever else the machine is
    // doing slows them alike; the results are deterministic, so only the
    // first repeat is scored and the others only timed.
    for (int rep = 0; rep < o.repeat; ++rep) {
      for (const auto& v : variants) {
        std::unique_ptr<ev::EvalTracker> tracker = make_tracker(v);
        const auto progress = [&](size_t done, size_t total) {
          if (!o.quiet && tty)
            std::fprintf(stderr, "\r[%zu/%zu] %-20s %-9s frame %zu/%zu   ", si + 1, seqs.size(),
                         seq.name.c_str(), v.c_str(), done, total);
        };
        const ev::SequenceResult r = ev::run_sequence(seq, *tracker, po, progress);
        auto& seconds = run_seconds[v];
        seconds.resize(o.repeat, 0.0);
        seconds[rep] += r.total.seconds;
        if (rep > 0)
          continue;
        auto& vj = out["variants"][v];
        vj["sequences"][seq.name] = r.total.to_json();
        if (seq.multi_target)
          for (const auto& [id, m] : r.per_target) {
            ev::Metrics mm = m;
            vj["sequences"][seq.name + "/id" + std::to_string(id)] = mm.to_json();
          }
        if (o.replicates > 1)
          vj["sequences"][seq.name]["replicates"] =
              replicate_figures(seq, r.total, o, po, [&] { return make_tracker(v); });
        totals[v].merge(r.total);
        if (trace)
          for (const auto& rec : r.records)
            trace << seq.name << ',' << v << ',' << rec.frame << ',' << rec.target << ','
                  << rec.truth.x << ',' << rec.truth.y << ',' << rec.truth.w << ',' << rec.truth.h
                  << ',' << rec.output.x << ',' << rec.output.y << ',' << rec.output.w << ','
                  << rec.output.h << ',' << rec.predicted.x << ',' << rec.predicted.y << ','
                  << rec.confidence << '\n';
        if (seq.name == plot_seq && v == o.plot_variant)
          plot_trace = r.trace;
        if (!o.quiet)
          spdlog::info("{:<20} {:<9} failures {:>3}  accuracy {:.3f}  pos_err {:.2f}  zero-vel "
                       "{:.2f}  {:.1f} fps",
                       seq.name, v, r.total.failures, r.total.accuracy.value(),
                       r.total.pos_err.value(), r.total.pos_err_zero_velocity.value(),
                       r.total.seconds > 0 ? r.total.target_frames / r.total.seconds : 0.0);
      }
    }
    seq = ev::Sequence{}; // drop the decoded frames
  }
  if (tty && !o.quiet)
    std::fprintf(stderr, "\r%80s\r", "");
  for (const auto& v : variants) {
    // Timing: the median over repeats of the whole run's tracker time.
    std::vector<double> s = run_seconds[v];
    std::sort(s.begin(), s.end());
    totals[v].seconds = s.empty() ? 0.0 : s[s.size() / 2];
    out["variants"][v]["summary"] = totals[v].to_json();
    out["variants"][v]["summary"]["repeats"] = o.repeat;
    if (o.replicates > 1)
      out["variants"][v]["summary"]["stability"] = stability_summary(out["variants"][v]);
  }

  std::printf("stride %d, detector %s, %zu sequence(s)\n", o.stride, detector_name.c_str(),
              seqs.size());
  print_table(out["variants"], variants);
  if (o.replicates > 1)
    print_stability(out["variants"], variants);
  if (!o.json_file.empty()) {
    std::ofstream f(o.json_file);
    if (!f)
      throw std::runtime_error("cannot write " + o.json_file);
    f << out.dump(2) << "\n";
    spdlog::info("wrote {}", o.json_file);
  }
  if (!o.plot_file.empty()) {
    if (plot_trace.empty())
      throw std::runtime_error("--plot: no trace for sequence '" + plot_seq + "' and variant '" +
                               o.plot_variant + "' (check --plot-sequence and --plot-variant)");
    ev::write_error_plot(o.plot_file,
                         plot_seq + " (" + o.plot_variant + ", stride " + std::to_string(o.stride) +
                             ")",
                         plot_trace);
    spdlog::info("wrote {}", o.plot_file);
  }
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"motiontrack-eval: the paper's tracker against its baseline and peers, "
               "under the VOT supervised protocol"};
  Options o;
  app.add_option("dirs", o.dirs,
                 "sequence folders (frames + groundtruth.txt, or MOT gt.txt); "
                 "none: the built-in synthetic scene")
      ->check(CLI::ExistingDirectory);
  app.add_option("--variants", o.variants,
                 "comma-separated: baseline, asr, md, md+asr, mp, md+mp, mp+asr, full, csrt, kcf")
      ->capture_default_str();
  app.add_option("--init-jitter", o.init_jitter,
                 "move each (re)initialisation box by up to this many pixels (seeded): the "
                 "noise floor of a comparison")
      ->check(CLI::Range(0.0, 16.0));
  app.add_option("--jitter-seed", o.jitter_seed, "seed of --init-jitter")->capture_default_str();
  app.add_option("--replicates", o.replicates,
                 "score each variant this many times: the run, then replicates with the boxes "
                 "jittered (--init-jitter, else 0.01 px; seeds --jitter-seed + k), and report "
                 "each clip's spread")
      ->check(CLI::Range(1, 50))
      ->capture_default_str();
  app.add_option("--stride", o.stride, "process every Nth frame")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--detector", o.detector,
                 "nanotrack-v2 | nanotrack-v3 | ncc (default: nanotrack-v2 "
                 "when the models are found, else ncc)");
  app.add_option("--models", o.models,
                 "folder holding nanotrack-v2/ and nanotrack-v3/ "
                 "(default: $MOTIONTRACK_MODELS, then ../shared/models)");
  app.add_option("--backend", o.backend,
                 "NanoTrack backend: auto | xnnpack | opencv | opencl | cuda")
      ->check(CLI::IsMember({"auto", "xnnpack", "opencv", "opencl", "cuda", "cpu"}))
      ->capture_default_str();
  app.add_option("--threads", o.threads, "OpenCV threads (1 for the single-thread figures)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--repeat", o.repeat, "time every run this many times, interleaved (fps = median)")
      ->check(CLI::Range(1, 50))
      ->capture_default_str();
  app.add_option("--json", o.json_file, "write the results as JSON");
  app.add_option("--export-mot", o.export_mot,
                 "instead of scoring: track each sequence in one pass from its first-frame "
                 "targets and write MOTChallenge files DIR/<variant>/<sequence>.txt (and the "
                 "ground truth, DIR/gt/<sequence>.txt)");
  app.add_option("--trace", o.trace_file,
                 "write every scored frame as CSV (sequence, variant, "
                 "frame, target, truth, output, predicted centre)");
  app.add_option("--plot", o.plot_file, "write a PNG of the per-frame predicted-centre error");
  app.add_option("--plot-sequence", o.plot_sequence, "sequence to plot (default: the first)");
  app.add_option("--plot-variant", o.plot_variant, "variant to plot")->capture_default_str();
  app.add_option("--synthetic-targets", o.synthetic_targets, "targets in the synthetic scene")
      ->check(CLI::Range(1, 16))
      ->capture_default_str();
  app.add_option("--synthetic-frames", o.synthetic_frames, "frames in the synthetic scene")
      ->check(CLI::Range(10, 5000))
      ->capture_default_str();
  app.add_flag("--quiet,-q", o.quiet, "no progress or per-sequence lines");
  app.add_flag("--live", o.live,
               "run each sequence through the real LivePipeline and the evaluator's path "
               "(first-frame targets, no re-initialisation) and compare them; exit 3 when the "
               "boxes differ");
  app.add_option("--workers", o.workers, "--live: detection workers")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  add_method_options(app, o.tracker);
  CLI11_PARSE(app, argc, argv);
  try {
    return run(o);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
