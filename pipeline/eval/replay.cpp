#include "pipeline/eval/replay.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include "pipeline/live/live_pipeline.h"

namespace motiontrack::eval {
namespace {

// The ground-truth ids annotated on frame 0, in id order: the order in
// which both paths add them, so tracker id i + 1 is the i-th of these.
std::vector<int> first_targets(const Sequence& seq) {
  std::vector<int> ids;
  for (const auto& [id, boxes] : seq.truth)
    if (!boxes.empty() && boxes[0])
      ids.push_back(id);
  if (ids.empty())
    throw std::runtime_error("sequence " + seq.name + " has no target on its first frame");
  return ids;
}

class CollectBoxes final : public TrackSink {
public:
  explicit CollectBoxes(std::vector<int> gt_ids) : gt_ids_(std::move(gt_ids)) {}
  void on_frame(const FrameTracks& f) override {
    std::map<int, Box> frame;
    for (const auto& rec : f.tracks) {
      const size_t i = size_t(rec.id - 1);
      // A target added on this frame reports its initial box: it is scored
      // from the next frame, as the offline path's adds are.
      if (i < gt_ids_.size() && f.index > 0)
        frame[gt_ids_[i]] = rec.result.box;
    }
    std::lock_guard lock(mu_);
    if (f.index >= 0 && size_t(f.index) >= boxes_.size())
      boxes_.resize(size_t(f.index) + 1);
    boxes_[size_t(f.index)] = std::move(frame);
  }
  std::vector<std::map<int, Box>> take() {
    std::lock_guard lock(mu_);
    return std::move(boxes_);
  }

private:
  std::vector<int> gt_ids_;
  std::mutex mu_;
  std::vector<std::map<int, Box>> boxes_;
};

// Every track of every frame, as MOTChallenge records.
class CollectRecords final : public TrackSink {
public:
  void on_frame(const FrameTracks& f) override {
    std::lock_guard lock(mu_);
    for (const auto& rec : f.tracks)
      records_.push_back({int(f.index) + 1, rec.id, rec.result.box, rec.result.confidence, 0});
    frames_ = std::max(frames_, f.index + 1);
  }
  std::vector<MotRecord> take(int64_t& frames) {
    std::lock_guard lock(mu_);
    frames = frames_;
    return std::move(records_);
  }

private:
  std::mutex mu_;
  std::vector<MotRecord> records_;
  int64_t frames_ = 0;
};

StreamParams folder_stream(const Sequence& seq) {
  StreamParams sp;
  sp.id = seq.name;
  sp.source.uri = std::filesystem::path(seq.frames.at(0)).parent_path().string();
  sp.source.kind = SourceKind::Folder;
  return sp;
}

} // namespace

std::vector<MotRecord> replay_live_mot(const Sequence& seq, const TrackerParams& tracker,
                                       const DetectorParams& detector, int workers,
                                       const AutoTargetConfig& auto_targets,
                                       const ObjectDetectorParams& objects) {
  StreamParams sp = folder_stream(seq);
  sp.auto_targets = auto_targets;
  sp.auto_targets.enabled = true;
  LivePipelineParams lp;
  lp.workers = workers;
  lp.object_detector = objects;
  lp.max_targets_per_stream = std::max(lp.max_targets_per_stream, auto_targets.rules.max_targets);
  lp.max_targets = std::max(lp.max_targets, lp.max_targets_per_stream);
  LivePipeline pipeline(lp, tracker, detector, {sp});
  auto sink = std::make_shared<CollectRecords>();
  pipeline.add_sink(sink);
  pipeline.start();
  if (!pipeline.wait_until_done(3600))
    throw std::runtime_error("live replay of " + seq.name + " did not finish within an hour");
  pipeline.stop();
  int64_t frames = 0;
  std::vector<MotRecord> out = sink->take(frames);
  if (size_t(frames) != seq.frames.size())
    throw std::runtime_error("live replay of " + seq.name + ": " + std::to_string(frames) +
                             " frames published, " + std::to_string(seq.frames.size()) +
                             " in the sequence");
  return out;
}

Replay replay_live(const Sequence& seq, const TrackerParams& tracker,
                   const DetectorParams& detector, int workers) {
  const std::vector<int> ids = first_targets(seq);
  StreamParams sp = folder_stream(seq);
  for (const int id : ids)
    sp.targets.push_back({*seq.truth.at(id)[0], "gt" + std::to_string(id)});
  LivePipelineParams lp;
  lp.workers = workers;
  lp.max_targets_per_stream = std::max(lp.max_targets_per_stream, int(ids.size()));
  const auto t0 = std::chrono::steady_clock::now();
  LivePipeline pipeline(lp, tracker, detector, {sp});
  auto sink = std::make_shared<CollectBoxes>(ids);
  pipeline.add_sink(sink);
  pipeline.start();
  if (!pipeline.wait_until_done(3600))
    throw std::runtime_error("live replay of " + seq.name + " did not finish within an hour");
  pipeline.stop();
  Replay r;
  r.boxes = sink->take();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.boxes.size() != seq.frames.size())
    throw std::runtime_error("live replay of " + seq.name + ": " + std::to_string(r.boxes.size()) +
                             " frames published, " + std::to_string(seq.frames.size()) +
                             " in the sequence");
  return r;
}

Replay replay_offline(const Sequence& seq, const TrackerParams& tracker,
                      std::shared_ptr<Detector> detector) {
  const std::vector<int> ids = first_targets(seq);
  const auto t0 = std::chrono::steady_clock::now();
  StreamTracker tr(tracker, std::move(detector));
  std::vector<Box> initial;
  for (const int id : ids)
    initial.push_back(*seq.truth.at(id)[0]);
  tr.set_initial_targets(initial);
  Replay r;
  std::map<int, int> gt_of; // tracker id → ground-truth id
  for (size_t f = 0; f < seq.frames.size(); ++f) {
    const cv::Mat img = seq.load_frame(f);
    std::map<int, Box> frame;
    for (const TargetResult& t : tr.process(img, double(f)).targets)
      frame[gt_of.at(t.id)] = t.box;
    if (f == 0)
      for (size_t i = 0; i < ids.size(); ++i)
        gt_of[tr.add_target(img, initial[i], 0.0)] = ids[i];
    r.boxes.push_back(std::move(frame));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

ReplayScore score_replay(const Sequence& seq, const Replay& r) {
  ReplayScore s;
  double sum = 0;
  for (size_t f = 1; f < r.boxes.size() && f < seq.frames.size(); ++f)
    for (const auto& [id, boxes] : seq.truth) {
      if (!boxes[f] || !boxes[0])
        continue;
      ++s.target_frames;
      const auto it = r.boxes[f].find(id);
      const double o = it == r.boxes[f].end() ? 0.0 : iou(it->second, *boxes[f]);
      sum += o;
      s.zero_overlap += it != r.boxes[f].end() && o <= 0;
    }
  s.mean_iou = s.target_frames ? sum / double(s.target_frames) : 0.0;
  return s;
}

ReplayDiff compare_replays(const Replay& a, const Replay& b) {
  ReplayDiff d;
  const size_t n = std::max(a.boxes.size(), b.boxes.size());
  for (size_t f = 0; f < n; ++f) {
    static const std::map<int, Box> none;
    const auto& fa = f < a.boxes.size() ? a.boxes[f] : none;
    const auto& fb = f < b.boxes.size() ? b.boxes[f] : none;
    for (const auto& [id, x] : fa) {
      const auto it = fb.find(id);
      if (it == fb.end()) {
        ++d.mismatched;
        continue;
      }
      const Box& y = it->second;
      d.max_px = std::max({d.max_px, std::abs(x.x - y.x), std::abs(x.y - y.y), std::abs(x.w - y.w),
                           std::abs(x.h - y.h)});
    }
    for (const auto& [id, y] : fb)
      d.mismatched += fa.count(id) == 0;
  }
  return d;
}

} // namespace motiontrack::eval
