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
#include <type_traits>
#include <variant>

#include <CLI/CLI.hpp>
#include <opencv2/core/utility.hpp>
#include <spdlog/spdlog.h>

#include "pipeline/common/data_paths.h"
#include "pipeline/detect/model_files.h"
#include "pipeline/detect/object_detector.h"
#include "pipeline/eval/mot_metrics.h"
#include "pipeline/eval/plot.h"
#include "pipeline/eval/protocol.h"
#include "pipeline/eval/replay.h"
#include "pipeline/eval/sequence.h"
#include "pipeline/track/auto_targets.h"
#include "pipeline/track/byte_tracker.h"
#include "pipeline/track/tracker_options.h"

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
  bool mot = false;
  int cadence = 1; // the object detector runs every this many frames
  bool auto_targets = false;
  bool no_correction = false; // --auto-targets: confirming detections do not correct the tracks
  double reacquire_s = 0;     // --auto-targets: an ended track may be found again this long
  std::vector<std::string> score_mot; // ground truth, output
  int synthetic_targets = 3, synthetic_frames = 150;
  mt::TrackerParams tracker;
};

// Every parameter of the method's table (pipeline/track/tracker_options.h)
// as an option, with the table's range and meaning. The variant switches
// (MD, MP, ASR) are --variants' business.
void add_method_options(CLI::App& app, mt::TrackerParams& p) {
  auto* g = "Method parameters";
  for (const mt::TrackerOption& t : mt::tracker_options()) {
    if (!*t.flag)
      continue;
    std::visit(
        [&](auto* value) {
          using T = std::remove_pointer_t<decltype(value)>;
          if constexpr (std::is_same_v<T, bool>)
            app.add_flag(t.flag, *value, t.help)->group(g);
          else
            app.add_option(t.flag, *value, t.help)
                ->check(CLI::Range(T(t.lo), T(t.hi)))
                ->group(g)
                ->capture_default_str();
        },
        t.field(p));
  }
}

// The `tracker:` section of a server config onto `p`, read as the server
// reads it; the rest of the file is the server's business.
void read_tracker_config(const std::string& file, mt::TrackerParams& p) {
  constexpr std::uintmax_t kMaxConfigBytes = 4u << 20;
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (ec || size > kMaxConfigBytes)
    throw CLI::ValidationError(
        "--config",
        file + ": " + (ec ? "cannot be read: " + ec.message() : "larger than 4 MiB, not a config"));
  std::ifstream in(file, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  try {
    mt::YamlSection top(mt::read_yaml(text.str(), file), "", file);
    mt::read_tracker_section(top.section("tracker"), p);
  } catch (const mt::ConfigError& e) {
    throw CLI::ValidationError("--config", e.what());
  }
}

// The method's parameters as run (before each variant sets its switches),
// keyed as a config names them: what a result needs to be run again.
nlohmann::json parameters_json(mt::TrackerParams p) {
  nlohmann::json out = nlohmann::json::object();
  for (const mt::TrackerOption& t : mt::tracker_options())
    std::visit([&](auto* value) { out[t.path()] = *value; }, t.field(p));
  return out;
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

// A JSON document written to `file`; a failed write is an error.
void write_json(const std::string& file, const nlohmann::json& j) {
  std::ofstream f(file);
  if (!f)
    throw std::runtime_error("cannot write " + file);
  f << j.dump(2) << "\n";
  f.close();
  if (!f)
    throw std::runtime_error("writing " + file + " failed");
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
  if (!o.json_file.empty())
    write_json(o.json_file, out);
  return agree ? 0 : 3;
}

// One output's multi-object figures against its ground truth (CLEAR MOT,
// the identity measures, HOTA), counts of several sequences added up.
struct MotScore {
  ev::MotCounts mot;
  ev::HotaCounts hota;

  void add(const std::vector<ev::MotRecord>& truth, const std::vector<ev::MotRecord>& output) {
    mot += ev::mot_counts(truth, output);
    hota += ev::hota_counts(truth, output);
  }
  MotScore& operator+=(const MotScore& o) {
    mot += o.mot, hota += o.hota;
    return *this;
  }
  nlohmann::json to_json() const {
    const ev::MotSummary s = ev::mot_summary(mot);
    const ev::HotaSummary h = ev::hota_summary(hota);
    const ev::MotCounts& c = mot;
    return {{"mota", s.mota},
            {"motp", s.motp},
            {"idf1", s.idf1},
            {"idp", s.idp},
            {"idr", s.idr},
            {"recall", s.recall},
            {"precision", s.precision},
            {"hota", h.hota},
            {"det_a", h.det_a},
            {"ass_a", h.ass_a},
            {"loc_a", h.loc_a},
            {"frames", c.frames},
            {"objects", c.objects},
            {"unique_objects", c.unique_objects},
            {"mostly_tracked", c.mostly_tracked},
            {"partially_tracked", c.partially_tracked},
            {"mostly_lost", c.mostly_lost},
            {"false_positives", c.false_positives},
            {"misses", c.misses},
            {"switches", c.switches},
            {"fragmentations", c.fragmentations}};
  }
};

void print_mot_header() {
  std::printf("%-22s %-9s %7s %7s %7s %7s %7s %6s %6s %6s %5s\n", "sequence", "variant", "MOTA",
              "MOTP", "IDF1", "HOTA", "DetA", "FP", "FN", "IDs", "MT");
}

void print_mot_row(const std::string& seq, const std::string& v, const nlohmann::json& j) {
  std::printf("%-22s %-9s %7.3f %7.3f %7.3f %7.3f %7.3f %6ld %6ld %6ld %5d\n", seq.c_str(),
              v.c_str(), j["mota"].get<double>(), j["motp"].get<double>(), j["idf1"].get<double>(),
              j["hota"].get<double>(), j["det_a"].get<double>(), j["false_positives"].get<long>(),
              j["misses"].get<long>(), j["switches"].get<long>(), j["mostly_tracked"].get<int>());
}

// A sequence's ground truth as MOTChallenge records (frames from 1).
std::vector<ev::MotRecord> truth_records(const ev::Sequence& seq) {
  std::vector<ev::MotRecord> out;
  for (const auto& [id, track] : seq.truth)
    for (size_t i = 0; i < track.size(); ++i)
      if (track[i])
        out.push_back({int(i) + 1, id, *track[i], 1.0, 0});
  return out;
}

// The peer of the MOT figures, a --variants name of --mot and --export-mot.
constexpr const char* kDetectorOnlyPeer = "bytetrack";

// One pass over a sequence as a multi-object tracker gives it: MotionTrack's
// variants from the first frame's targets (the server's view: no
// re-initialisation, nobody starts the targets that come later), or the
// detector-only peer, YOLOX-nano's people every --cadence frames associated
// by ByteTrack's two rounds (the frames between coast on the filter).
class OnePass {
public:
  OnePass(const Options& o, std::shared_ptr<mt::Detector> detector,
          const mt::DetectorParams& detector_params)
      : o_(o), detector_(std::move(detector)), detector_params_(detector_params) {}

  std::vector<ev::MotRecord> records(const ev::Sequence& seq, const std::string& v) {
    if (v == kDetectorOnlyPeer)
      return peer_records(seq);
    if (v == "csrt" || v == "kcf")
      throw std::runtime_error("--mot and --export-mot run MotionTrack's variants and " +
                               std::string(kDetectorOnlyPeer) + ", not " + v);
    if (o_.auto_targets)
      return auto_target_records(seq, v);
    const ev::Replay r =
        ev::replay_offline(seq, mt::TrackerParams::variant(v, o_.tracker), detector_);
    std::vector<ev::MotRecord> out;
    for (size_t i = 0; i < r.boxes.size(); ++i)
      for (const auto& [id, box] : r.boxes[i])
        out.push_back({int(i) + 1, id, box, 1.0, 0});
    return out;
  }

private:
  // The people YOLOX-nano finds on one frame.
  std::vector<mt::ScoredBox> people(const cv::Mat& frame) {
    mt::ObjectDetector& detector = object_detector();
    const int person = detector.class_id("person");
    std::vector<mt::ScoredBox> out;
    for (const mt::ObjectDetection& d : detector.detect(frame))
      if (d.class_id == person)
        out.push_back({d.box, d.score});
    return out;
  }

  // --auto-targets: nobody gives targets; the object detector's people
  // start, confirm and end them every --cadence frames, and the paper's
  // tracker follows them on every frame.
  std::vector<ev::MotRecord> auto_target_records(const ev::Sequence& seq, const std::string& v) {
    mt::StreamTracker tracker(mt::TrackerParams::variant(v, o_.tracker), detector_);
    // Sequences carry no frame rate: a nominal 25 fps clock, and "not seen"
    // after three rounds unconfirmed whatever the cadence.
    constexpr double kNominalFps = 25;
    mt::AutoTargetParams params;
    params.not_seen_s = 3.0 * o_.cadence / kNominalFps;
    params.correct = !o_.no_correction;
    params.reacquire_s = o_.reacquire_s;
    if (o_.live) {
      // The server's path: the folder at 25 fps, the same rules.
      mt::AutoTargetConfig config;
      config.every_frames = o_.cadence;
      config.rules = params;
      return ev::replay_live_mot(seq, mt::TrackerParams::variant(v, o_.tracker), detector_params_,
                                 o_.workers, config);
    }
    mt::AutoTargets targets(params);
    std::vector<ev::MotRecord> out;
    for (size_t f = 0; f < seq.frames.size(); ++f) {
      const cv::Mat img = seq.load_frame(f);
      const mt::FrameResult r = tracker.process(img, double(f));
      for (const mt::TargetResult& t : r.targets)
        out.push_back({int(f) + 1, t.id, t.box, t.confidence, 0});
      if (f % size_t(o_.cadence) == 0)
        targets.apply(tracker, {img, double(f), double(f) / kNominalFps}, r.targets, people(img));
      else
        targets.end_departed(tracker, {img, double(f), double(f) / kNominalFps}, r.targets);
    }
    return out;
  }

  std::vector<ev::MotRecord> peer_records(const ev::Sequence& seq) {
    mt::ByteTracker tracker;
    std::vector<ev::MotRecord> out;
    for (size_t f = 0; f < seq.frames.size(); ++f) {
      std::vector<mt::ByteTrackOutput> tracks;
      if (f % size_t(o_.cadence) == 0) {
        tracks = tracker.update(people(seq.load_frame(f)));
      } else {
        tracks = tracker.coast();
      }
      for (const mt::ByteTrackOutput& t : tracks)
        out.push_back({int(f) + 1, t.id, t.box, t.score, 0});
    }
    return out;
  }

  // YOLOX-nano from the models folder, down to ByteTrack's weak detections.
  mt::ObjectDetector& object_detector() {
    if (!object_detector_) {
      const std::string models = mt::resolve_models_dir(o_.models);
      mt::ObjectDetectorParams p;
      p.model_dir = (std::filesystem::path(models) / "yolox-nano").string();
      p.min_score = mt::ByteTrackParams{}.low_score;
      object_detector_ = mt::ObjectDetector::create(p);
      spdlog::info("{}: YOLOX-nano on {}, detections every {} frame(s)", kDetectorOnlyPeer,
                   object_detector_->backend(), o_.cadence);
    }
    return *object_detector_;
  }

  const Options& o_;
  std::shared_ptr<mt::Detector> detector_;
  mt::DetectorParams detector_params_; // the live path's (each worker makes its own)
  std::unique_ptr<mt::ObjectDetector> object_detector_;
};

// --score-mot GT OUTPUT: two MOTChallenge files scored, nothing tracked.
int score_mot_files(const Options& o) {
  MotScore score;
  score.add(ev::read_mot_file(o.score_mot[0]), ev::read_mot_file(o.score_mot[1]));
  const nlohmann::json j = score.to_json();
  print_mot_header();
  print_mot_row(std::filesystem::path(o.score_mot[1]).filename().string(), "-", j);
  if (!o.json_file.empty())
    write_json(
        o.json_file,
        {{"mode", "score-mot"}, {"truth", o.score_mot[0]}, {"output", o.score_mot[1]}, {"mot", j}});
  return 0;
}

// --mot: each sequence tracked in one pass from its first-frame targets (the
// server's view: no re-initialisation, nobody starts the targets that come
// later) and scored as a multi-object tracker, each variant side by side.
int score_mot(const Options& o, const std::vector<ev::Sequence>& seqs,
              const std::shared_ptr<mt::Detector>& detector,
              const mt::DetectorParams& detector_params, const std::vector<std::string>& variants) {
  nlohmann::json out = {{"mode", "mot"}, {"parameters", parameters_json(o.tracker)}};
  out["cadence"] = o.cadence;
  out["path"] = o.live ? "live" : "evaluator";
  std::map<std::string, MotScore> totals;
  OnePass one_pass(o, detector, detector_params);
  print_mot_header();
  for (const ev::Sequence& seq : seqs) {
    const std::vector<ev::MotRecord> truth = truth_records(seq);
    for (const auto& v : variants) {
      MotScore score;
      score.add(truth, one_pass.records(seq, v));
      out["variants"][v]["sequences"][seq.name] = score.to_json();
      print_mot_row(seq.name, v, out["variants"][v]["sequences"][seq.name]);
      totals[v] += score;
    }
  }
  for (const auto& v : variants) {
    out["variants"][v]["summary"] = totals[v].to_json();
    print_mot_row("all", v, out["variants"][v]["summary"]);
  }
  if (!o.json_file.empty())
    write_json(o.json_file, out);
  return 0;
}

// --export-mot DIR: each sequence tracked in one pass from its first-frame
// targets (the server's view, no re-initialisation), written as MOTChallenge
// files DIR/<variant>/<sequence>.txt, with the ground truth in
// DIR/gt/<sequence>.txt, so that TrackEval or py-motmetrics score them.
int export_mot(const Options& o, const std::vector<ev::Sequence>& seqs,
               const std::shared_ptr<mt::Detector>& detector,
               const mt::DetectorParams& detector_params,
               const std::vector<std::string>& variants) {
  namespace fs = std::filesystem;
  const auto write = [](const fs::path& file, const auto& each_line) {
    fs::create_directories(file.parent_path());
    std::ofstream f(file);
    if (!f)
      throw std::runtime_error("cannot write " + file.string());
    each_line(f);
    f.close();
    if (!f)
      throw std::runtime_error("writing " + file.string() + " failed");
    spdlog::info("wrote {}", file.string());
  };
  OnePass one_pass(o, detector, detector_params);
  for (const ev::Sequence& seq : seqs) {
    write(fs::path(o.export_mot) / "gt" / (seq.name + ".txt"), [&](std::ofstream& f) {
      for (size_t i = 0; i < seq.frames.size(); ++i)
        for (const auto& [id, track] : seq.truth)
          if (i < track.size() && track[i])
            f << ev::mot_line(int(i) + 1, id, *track[i], 1.0) << '\n';
    });
    for (const auto& v : variants) {
      const std::vector<ev::MotRecord> records = one_pass.records(seq, v);
      write(fs::path(o.export_mot) / v / (seq.name + ".txt"), [&](std::ofstream& f) {
        for (const ev::MotRecord& r : records)
          f << ev::mot_line(r.frame, r.id, r.box, r.confidence) << '\n';
      });
    }
  }
  return 0;
}

struct DetectorChoice {
  std::string name;
  mt::DetectorParams params;
};

// --detector, or NanoTrack v2 where its models are found and NCC where
// not; with its models folder and the backend every detector will use.
DetectorChoice choose_detector(const Options& o) {
  const std::string models = mt::resolve_models_dir(o.models);
  DetectorChoice d{o.detector, {}};
  if (d.name.empty()) {
    const bool found =
        !models.empty() && mt::has_nanotrack_model(std::filesystem::path(models) / "nanotrack-v2");
    d.name = found ? "nanotrack-v2" : "ncc";
    spdlog::info("detector: {} ({})", d.name,
                 found ? "NanoTrack models found in " + models
                       : "no NanoTrack models found (--models, MOTIONTRACK_MODELS or the "
                         "repository's models/); "
                         "using the model-free NCC detector");
  } else {
    spdlog::info("detector: {} (chosen by --detector)", d.name);
  }
  d.params.kind = mt::parse_detector_kind(d.name);
  d.params.backend = o.backend;
  if (d.params.kind != mt::DetectorKind::Ncc) {
    if (models.empty())
      throw std::runtime_error("--detector " + d.name +
                               " needs the models folder (--models or MOTIONTRACK_MODELS)");
    d.params.model_dir = (std::filesystem::path(models) / d.name).string();
    std::string why;
    d.params.backend = mt::resolve_detector_backend(d.params, &why); // one for every detector made
    spdlog::info("backend: {}{}", d.params.backend, why.empty() ? "" : " (" + why + ")");
  }
  return d;
}

// --variants, every name checked before anything runs.
std::vector<std::string> checked_variants(const Options& o) {
  const auto variants = split(o.variants, ',');
  if (variants.empty())
    throw std::runtime_error("--variants is empty");
  for (const auto& v : variants) {
    if (v == kDetectorOnlyPeer && !o.mot && o.export_mot.empty())
      throw std::runtime_error("--variants " + v + " is a peer of --mot and --export-mot only");
    if (v != "csrt" && v != "kcf" && v != kDetectorOnlyPeer)
      (void)mt::TrackerParams::variant(v);
  }
  return variants;
}

// The sequence folders given, or the built-in synthetic scene.
std::vector<ev::Sequence> load_sequences(const Options& o) {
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
  return seqs;
}

// --trace: one CSV row per scored target frame.
class TraceFile {
public:
  explicit TraceFile(const std::string& file) : file_(file) {
    if (file.empty())
      return;
    out_.open(file);
    if (!out_)
      throw std::runtime_error("cannot write " + file);
    out_ << "sequence,variant,frame,target,gt_x,gt_y,gt_w,gt_h,x,y,w,h,pred_cx,pred_cy,"
            "confidence\n";
  }

  void add(const std::string& seq, const std::string& v,
           const std::vector<ev::FrameRecord>& records) {
    if (!out_.is_open())
      return;
    for (const auto& rec : records)
      out_ << seq << ',' << v << ',' << rec.frame << ',' << rec.target << ',' << rec.truth.x << ','
           << rec.truth.y << ',' << rec.truth.w << ',' << rec.truth.h << ',' << rec.output.x << ','
           << rec.output.y << ',' << rec.output.w << ',' << rec.output.h << ',' << rec.predicted.x
           << ',' << rec.predicted.y << ',' << rec.confidence << '\n';
    if (!out_)
      throw std::runtime_error("writing " + file_ + " failed");
  }

  // Everything written out; a write that failed is an error.
  void close() {
    if (!out_.is_open())
      return;
    out_.close();
    if (!out_)
      throw std::runtime_error("writing " + file_ + " failed");
  }

private:
  std::string file_;
  std::ofstream out_;
};

// Every variant's scored runs, gathered sequence by sequence, and what is
// printed and written of them at the end.
class Scoreboard {
public:
  Scoreboard(const Options& o, const DetectorChoice& d, const std::string& first_sequence)
      : o_(o), detector_name_(d.name),
        plot_seq_(o.plot_sequence.empty() ? first_sequence : o.plot_sequence),
        trace_(o.trace_file) {
    out_ = {{"stride", o.stride},
            {"init_jitter", o.init_jitter},
            {"jitter_seed", o.jitter_seed},
            {"backend", d.params.backend},
            {"detector", d.name},
            {"variants", nlohmann::json::object()},
            {"parameters", parameters_json(o.tracker)}};
  }

  void add_time(const std::string& v, int rep, double seconds) {
    auto& s = run_seconds_[v];
    s.resize(size_t(o_.repeat), 0.0);
    s[size_t(rep)] += seconds;
  }

  // The scored (first) repeat of variant v on seq; `replicate` makes the
  // tracker for its jittered replicates.
  void add(const ev::Sequence& seq, const std::string& v, const ev::SequenceResult& r,
           const ev::ProtocolOptions& po,
           const std::function<std::unique_ptr<ev::EvalTracker>()>& replicate) {
    auto& vj = out_["variants"][v];
    vj["sequences"][seq.name] = r.total.to_json();
    if (seq.multi_target)
      for (const auto& [id, m] : r.per_target)
        vj["sequences"][seq.name + "/id" + std::to_string(id)] = m.to_json();
    if (o_.replicates > 1)
      vj["sequences"][seq.name]["replicates"] = replicate_figures(seq, r.total, o_, po, replicate);
    totals_[v].merge(r.total);
    trace_.add(seq.name, v, r.records);
    if (seq.name == plot_seq_ && v == o_.plot_variant)
      plot_trace_ = r.trace;
    if (!o_.quiet)
      spdlog::info("{:<20} {:<9} failures {:>3}  accuracy {:.3f}  pos_err {:.2f}  zero-vel "
                   "{:.2f}  {:.1f} fps",
                   seq.name, v, r.total.failures, r.total.accuracy.value(), r.total.pos_err.value(),
                   r.total.pos_err_zero_velocity.value(),
                   r.total.seconds > 0 ? r.total.target_frames / r.total.seconds : 0.0);
  }

  void finish(const std::vector<std::string>& variants, size_t sequences);

private:
  void summarise(const std::vector<std::string>& variants);
  void write_plot() const;

  const Options& o_;
  const std::string detector_name_, plot_seq_;
  TraceFile trace_;
  nlohmann::json out_;
  std::map<std::string, ev::Metrics> totals_;
  std::map<std::string, std::vector<double>> run_seconds_; // per variant, per repeat
  std::vector<ev::TracePoint> plot_trace_;
};

void Scoreboard::summarise(const std::vector<std::string>& variants) {
  for (const auto& v : variants) {
    // Timing: the median over repeats of the whole run's tracker time.
    std::vector<double> s = run_seconds_[v];
    std::sort(s.begin(), s.end());
    totals_[v].seconds = s.empty() ? 0.0 : s[s.size() / 2];
    auto& summary = out_["variants"][v]["summary"];
    summary = totals_[v].to_json();
    summary["repeats"] = o_.repeat;
    if (o_.replicates > 1)
      summary["stability"] = stability_summary(out_["variants"][v]);
  }
}

void Scoreboard::write_plot() const {
  if (plot_trace_.empty())
    throw std::runtime_error("--plot: no trace for sequence '" + plot_seq_ + "' and variant '" +
                             o_.plot_variant + "' (check --plot-sequence and --plot-variant)");
  ev::write_error_plot(o_.plot_file,
                       plot_seq_ + " (" + o_.plot_variant + ", stride " +
                           std::to_string(o_.stride) + ")",
                       plot_trace_);
  spdlog::info("wrote {}", o_.plot_file);
}

void Scoreboard::finish(const std::vector<std::string>& variants, size_t sequences) {
  trace_.close();
  summarise(variants);
  std::printf("stride %d, detector %s, %zu sequence(s)\n", o_.stride, detector_name_.c_str(),
              sequences);
  print_table(out_["variants"], variants);
  if (o_.replicates > 1)
    print_stability(out_["variants"], variants);
  if (!o_.json_file.empty()) {
    write_json(o_.json_file, out_);
    spdlog::info("wrote {}", o_.json_file);
  }
  if (!o_.plot_file.empty())
    write_plot();
}

// Every variant on every sequence under the supervised protocol.
void score_sequences(const Options& o, std::vector<ev::Sequence>& seqs,
                     const std::shared_ptr<mt::Detector>& detector,
                     const std::vector<std::string>& variants, Scoreboard& board) {
  ev::ProtocolOptions po;
  po.stride = o.stride;
  po.init_jitter = o.init_jitter;
  po.jitter_seed = o.jitter_seed;
  const auto make_tracker = [&](const std::string& v) {
    return (v == "csrt" || v == "kcf")
               ? ev::make_opencv_tracker(v)
               : ev::make_motiontrack(mt::TrackerParams::variant(v, o.tracker), detector);
  };
  const bool tty = isatty(STDERR_FILENO);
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
        board.add_time(v, rep, r.total.seconds);
        if (rep == 0)
          board.add(seq, v, r, po, [&] { return make_tracker(v); });
      }
    }
    seq = ev::Sequence{}; // drop the decoded frames
  }
  if (tty && !o.quiet)
    std::fprintf(stderr, "\r%80s\r", "");
}

int run(const Options& o) {
  cv::setNumThreads(o.threads);
  if (!o.score_mot.empty())
    return score_mot_files(o);
  const DetectorChoice detector_choice = choose_detector(o);
  const auto variants = checked_variants(o);
  std::vector<ev::Sequence> seqs = load_sequences(o);
  const bool one_pass = o.mot || !o.export_mot.empty();
  if (o.live && one_pass && !o.auto_targets)
    throw std::runtime_error("--live with --mot or --export-mot runs --auto-targets (the "
                             "first-frame targets' two paths are compared by --live alone)");
  if (o.live && !one_pass)
    return run_live(o, seqs, detector_choice.params, variants);
  std::shared_ptr<mt::Detector> detector = mt::Detector::create(detector_choice.params);
  if (!o.export_mot.empty())
    return export_mot(o, seqs, detector, detector_choice.params, variants);
  if (o.mot)
    return score_mot(o, seqs, detector, detector_choice.params, variants);
  Scoreboard board(o, detector_choice, seqs.front().name);
  score_sequences(o, seqs, detector, variants, board);
  board.finish(variants, seqs.size());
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
                 "comma-separated: baseline, asr, md, md+asr, mp, md+mp, mp+asr, full, csrt, kcf; "
                 "bytetrack (with --mot or --export-mot: the detector-only peer)")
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
  app.add_flag("--mot", o.mot,
               "instead of the supervised protocol: track each sequence in one pass from its "
               "first-frame targets and score it as a multi-object tracker (MOTA, MOTP, IDF1, "
               "IDP, IDR, MT/PT/ML, FP, FN, identity switches, fragmentations, HOTA, DetA, "
               "AssA, LocA)");
  app.add_flag("--auto-targets", o.auto_targets,
               "--mot, --export-mot: MotionTrack's variants start from no targets; the object "
               "detector's people start, confirm and end them every --cadence frames");
  app.add_flag("--no-correction", o.no_correction,
               "--auto-targets: a confirming detection does not correct the track it covers "
               "(the ablation of that step)");
  app.add_option("--reacquire-s", o.reacquire_s,
                 "--auto-targets: an ended track may be found again by its appearance for this "
                 "long (auto_targets.reacquire_s; 0: never)")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  app.add_option("--cadence", o.cadence,
                 "--mot, --export-mot: the detector-only peer (--variants bytetrack) runs the "
                 "object detector every this many frames")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--score-mot", o.score_mot,
                 "score a MOTChallenge output file against a ground-truth file (GT OUTPUT) "
                 "with the --mot figures; nothing is tracked")
      ->expected(2)
      ->check(CLI::ExistingFile);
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
               "boxes differ. With --mot --auto-targets (or --export-mot): the product's "
               "figures of the live path (the server's automatic targets)");
  app.add_option("--workers", o.workers, "--live: detection workers")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  // Before the method's options: CLI11 applies options in the order they were
  // added, so each of them given beside --config overrides the file's value.
  app.add_option_function<std::string>(
         "--config", [&](const std::string& file) { read_tracker_config(file, o.tracker); },
         "a server config (YAML) whose tracker: section sets the method's parameters, read as "
         "the server reads it; the options below override it")
      ->group("Method parameters");
  add_method_options(app, o.tracker);
  bool print_parameters = false;
  app.add_flag("--print-parameters", print_parameters,
               "print the method's parameters as a Markdown table (key, default, range, option, "
               "meaning: docs/configuration.md holds it) and exit");
  CLI11_PARSE(app, argc, argv);
  if (print_parameters) {
    std::cout << mt::tracker_options_markdown();
    return 0;
  }
  try {
    return run(o);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
