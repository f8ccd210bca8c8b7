#include "pipeline/eval/protocol.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <random>

namespace motiontrack::eval {

void Metrics::merge(const Metrics& o) {
  frames += o.frames;
  failures += o.failures;
  id_swaps += o.id_swaps;
  shown_present += o.shown_present;
  shown_absent += o.shown_absent;
  hidden_present += o.hidden_present;
  hidden_absent += o.hidden_absent;
  accuracy.merge(o.accuracy);
  pos_err.merge(o.pos_err);
  out_err.merge(o.out_err);
  pos_err_zero_velocity.merge(o.pos_err_zero_velocity);
  vel_err.merge(o.vel_err);
  vel_cos.merge(o.vel_cos);
  vel_mag.merge(o.vel_mag);
  seconds += o.seconds;
  target_frames += o.target_frames;
  segments.insert(segments.end(), o.segments.begin(), o.segments.end());
  sequence_accuracy.merge(o.sequence_accuracy);
  tracked_overlap.merge(o.tracked_overlap);
}

nlohmann::json Metrics::to_json() const {
  std::pair<int, int> range;
  const double eao = expected_average_overlap(segments, 100, 356, &range);
  // "in view" as the positive class: shown = the tracker says in view.
  const double tp = double(shown_present), fp = double(shown_absent), fn = double(hidden_present);
  const double precision = tp + fp > 0 ? tp / (tp + fp) : 1.0;
  const double recall = tp + fn > 0 ? tp / (tp + fn) : 1.0;
  const double f = precision + recall > 0 ? 2 * precision * recall / (precision + recall) : 0.0;
  return {{"frames", frames},
          {"failures", failures},
          {"failures_per_100", frames ? 100.0 * failures / frames : 0.0},
          {"id_swaps", id_swaps},
          {"presence",
           {{"in_view_shown", shown_present},
            {"out_of_view_shown", shown_absent},
            {"in_view_hidden", hidden_present},
            {"out_of_view_hidden", hidden_absent},
            {"precision", precision},
            {"recall", recall},
            {"f_score", f}}},
          {"accuracy", sequence_accuracy.n ? sequence_accuracy.value() : accuracy.value()},
          {"accuracy_pooled", accuracy.value()},
          {"eao", eao},
          {"eao_range", {range.first, range.second}},
          {"pos_err", pos_err.value()},
          {"out_err", out_err.value()},
          {"pos_err_zero_velocity", pos_err_zero_velocity.value()},
          {"vel_err", vel_err.value()},
          {"vel_cos", vel_cos.value()},
          {"vel_mag", vel_mag.value()},
          {"fps", seconds > 0 ? target_frames / seconds : 0.0},
          {"ms_per_target_frame", target_frames ? 1000.0 * seconds / target_frames : 0.0}};
}

namespace {

struct TargetRun {
  bool active = false;
  int tracker_id = 0;
  int since_init = 0;
  int wait = 0; // processed frames left before re-initialisation
  std::optional<cv::Point2d> prev_out, prev_truth;
  Segment segment;
};

double dist(cv::Point2d a, cv::Point2d b) {
  return std::hypot(a.x - b.x, a.y - b.y);
}

// The initialisation box of `opts` (see init_jitter): the same shift for the
// same sequence, target, frame and seed.
Box jittered(const Box& b, const ProtocolOptions& opts, const std::string& seq, int id,
             size_t frame) {
  if (opts.init_jitter <= 0)
    return b;
  std::seed_seq seed{uint32_t(std::hash<std::string>{}(seq)), uint32_t(id), uint32_t(frame),
                     opts.jitter_seed};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-opts.init_jitter, opts.init_jitter);
  Box out = b;
  out.x += u(rng);
  out.y += u(rng);
  return out;
}

// One sequence through the protocol: each target's run (initialised,
// scored, failed and re-initialised after the gap) frame by frame.
class SequenceRun {
public:
  SequenceRun(const Sequence& seq, EvalTracker& tracker, const ProtocolOptions& opts)
      : seq_(seq), tracker_(tracker), opts_(opts), trace_id_(seq.truth.begin()->first) {
    res_.name = seq.name;
    for (const auto& [id, boxes] : seq.truth) {
      size_t first = boxes.size(), last = 0;
      for (size_t f = 0; f < boxes.size(); ++f)
        if (boxes[f])
          first = std::min(first, f), last = f;
      life_[id] = {first, last};
      runs_[id];
      res_.per_target[id];
    }
    std::vector<Box> first;
    for (const auto& [id, boxes] : seq.truth)
      if (!boxes.empty() && boxes[0])
        first.push_back(jittered(*boxes[0], opts, seq.name, id, 0));
    tracker.set_initial_targets(first);
  }

  void process(size_t f) {
    const cv::Mat img = seq_.load_frame(f);
    const auto t0 = std::chrono::steady_clock::now();
    const auto outs = tracker_.step(img, double(f));
    const auto t1 = std::chrono::steady_clock::now();
    res_.total.seconds += std::chrono::duration<double>(t1 - t0).count();
    res_.total.target_frames += long(outs.size());
    std::map<int, Box> scored; // this frame's outputs, by ground-truth id (for id_swaps)
    for (auto& [id, run] : runs_)
      if (const auto box = score(id, run, f, img, outs))
        scored[id] = *box;
    count_id_swaps(scored, f);
  }

  SequenceResult finish();

private:
  // Target `id` on frame f: the box it is scored with, if any.
  std::optional<Box> score(int id, TargetRun& run, size_t f, const cv::Mat& img,
                           const std::map<int, StepOutput>& outs);
  void start(int id, TargetRun& run, size_t f, const cv::Mat& img, const Box& truth) {
    // Initialisation after the step: the target starts on this frame.
    run.active = true;
    run.tracker_id = tracker_.add(img, jittered(truth, opts_, seq_.name, id, f), double(f));
    run.since_init = 0;
    run.segment = Segment{};
    run.prev_out = run.prev_truth = truth.centre();
  }
  // After the target's last annotated frame: its run ends for good.
  void retire(Metrics& m, TargetRun& run) {
    if (!run.active)
      return;
    tracker_.remove(run.tracker_id);
    m.segments.push_back(std::move(run.segment));
    run = TargetRun{};
    run.wait = -1;
  }
  void fail(Metrics& m, TargetRun& run) {
    ++m.failures;
    run.segment.overlaps.push_back(0);
    run.segment.failed = true;
    m.segments.push_back(std::move(run.segment));
    tracker_.remove(run.tracker_id);
    run = TargetRun{};
    run.wait = opts_.reinit_gap;
  }
  void add_motion_errors(int id, Metrics& m, const TargetRun& run, size_t f, const StepOutput& out,
                         cv::Point2d truth_centre);
  void count_id_swaps(const std::map<int, Box>& scored, size_t f);

  const Sequence& seq_;
  EvalTracker& tracker_;
  const ProtocolOptions& opts_;
  const int trace_id_;
  SequenceResult res_;
  std::map<int, TargetRun> runs_;
  std::map<int, std::pair<size_t, size_t>> life_; // first and last annotated frame per id
};

std::optional<Box> SequenceRun::score(int id, TargetRun& run, size_t f, const cv::Mat& img,
                                      const std::map<int, StepOutput>& outs) {
  Metrics& m = res_.per_target[id];
  const auto [first, last] = life_[id];
  if (f < first)
    return std::nullopt;
  if (f > last) {
    retire(m, run);
    return std::nullopt;
  }
  if (run.wait < 0)
    return std::nullopt;
  const auto& truth = seq_.truth.at(id)[f];
  if (truth)
    ++m.frames;
  if (!run.active) {
    if (run.wait > 0)
      --run.wait;
    else if (truth)
      start(id, run, f, img, *truth);
    return std::nullopt;
  }
  const auto it = outs.find(run.tracker_id);
  if (it == outs.end()) { // the tracker gave it up
    fail(m, run);
    return std::nullopt;
  }
  const StepOutput& out = it->second;
  ++run.since_init;
  (out.in_view ? (truth ? m.shown_present : m.shown_absent)
               : (truth ? m.hidden_present : m.hidden_absent))++;
  if (!truth) { // unannotated frame (MOT): tracked, not scored
    run.prev_out = out.box.centre();
    run.prev_truth.reset();
    return std::nullopt;
  }
  const double overlap = iou(out.box, *truth);
  res_.records.push_back({int(f), id, *truth, out.box,
                          out.predicted.value_or(run.prev_out.value_or(out.box.centre())),
                          out.confidence});
  const cv::Point2d tc = truth->centre();
  add_motion_errors(id, m, run, f, out, tc);
  if (overlap <= 0) {
    fail(m, run);
    return std::nullopt;
  }
  run.segment.overlaps.push_back(overlap);
  m.tracked_overlap.add(overlap);
  if (run.since_init > opts_.burn_in)
    m.accuracy.add(overlap);
  run.prev_out = out.box.centre();
  run.prev_truth = tc;
  return out.box;
}

// The prediction's errors against the truth: position, against the
// zero-velocity prediction too, and the predicted displacement's.
void SequenceRun::add_motion_errors(int id, Metrics& m, const TargetRun& run, size_t f,
                                    const StepOutput& out, cv::Point2d tc) {
  if (!run.prev_out)
    return;
  const cv::Point2d pred = out.predicted.value_or(*run.prev_out);
  m.pos_err.add(dist(pred, tc));
  m.pos_err_zero_velocity.add(dist(*run.prev_out, tc));
  m.out_err.add(dist(out.box.centre(), tc));
  if (id == trace_id_)
    res_.trace.push_back({int(f), dist(pred, tc), dist(*run.prev_out, tc)});
  if (!run.prev_truth)
    return;
  const cv::Point2d vp = pred - *run.prev_out, vt = tc - *run.prev_truth;
  m.vel_err.add(dist(vp, vt));
  m.vel_mag.add(std::abs(std::hypot(vp.x, vp.y) - std::hypot(vt.x, vt.y)));
  const double np = std::hypot(vp.x, vp.y), nt = std::hypot(vt.x, vt.y);
  if (np > 1e-9 && nt > 1e-9)
    m.vel_cos.add(vp.dot(vt) / (np * nt));
}

// A scored box that overlaps another target's truth (by 0.5 or more) more
// than its own is an identity swap.
void SequenceRun::count_id_swaps(const std::map<int, Box>& scored, size_t f) {
  for (const auto& [id, box] : scored) {
    const double own = iou(box, *seq_.truth.at(id)[f]);
    for (const auto& [other, boxes] : seq_.truth) {
      if (other == id || !boxes[f])
        continue;
      const double o = iou(box, *boxes[f]);
      if (o >= 0.5 && o > own) {
        ++res_.per_target[id].id_swaps;
        break;
      }
    }
  }
}

SequenceResult SequenceRun::finish() {
  for (auto& [id, run] : runs_)
    if (run.active)
      res_.per_target[id].segments.push_back(std::move(run.segment));
  const double secs = res_.total.seconds;
  const long tf = res_.total.target_frames;
  Metrics total;
  for (auto& [id, m] : res_.per_target) {
    // A target whose every scored stretch was shorter than the burn-in
    // (a short track, or a large stride) is judged on the frames it was
    // tracked, burn-in included: one failure must not make it a zero.
    m.sequence_accuracy = Mean{};
    if (m.accuracy.n > 0)
      m.sequence_accuracy.add(m.accuracy.value());
    else if (m.tracked_overlap.n > 0)
      m.sequence_accuracy.add(m.tracked_overlap.value());
    total.merge(m);
  }
  // A single-target sequence counts once; a many-target clip once per target.
  total.seconds = secs;
  total.target_frames = tf;
  res_.total = std::move(total);
  return std::move(res_);
}

} // namespace

SequenceResult run_sequence(const Sequence& seq, EvalTracker& tracker, const ProtocolOptions& opts,
                            const ProgressFn& progress) {
  SequenceRun run(seq, tracker, opts);
  const size_t stride = size_t(std::max(1, opts.stride));
  const size_t n = seq.frames.size();
  for (size_t f = 0; f < n; f += stride) {
    run.process(f);
    if (progress)
      progress(f + 1, n);
  }
  return run.finish();
}

double expected_average_overlap(const std::vector<Segment>& segments, int lo, int hi,
                                std::pair<int, int>* used) {
  size_t longest = 0;
  for (const Segment& s : segments)
    longest = std::max(longest, s.overlaps.size());
  if (longest == 0) {
    if (used)
      *used = {0, 0};
    return 0.0;
  }
  // A failed segment counts at every length (zero-padded), so the longest
  // length with data is the longest segment of either kind.
  int h = std::min<int>(hi, int(longest));
  int l = std::min(lo, h);
  if (l > h)
    l = h;
  if (h < hi && l == h)
    l = 1; // nothing reaches the VOT range: use every length
  if (used)
    *used = {l, h};
  double acc = 0;
  int count = 0;
  for (int ns = l; ns <= h; ++ns) {
    Mean phi;
    for (const Segment& s : segments) {
      if (!s.failed && int(s.overlaps.size()) < ns)
        continue;
      double sum = 0;
      for (int i = 0; i < ns; ++i)
        sum += i < int(s.overlaps.size()) ? s.overlaps[i] : 0.0;
      phi.add(sum / ns);
    }
    if (phi.n)
      acc += phi.value(), ++count;
  }
  return count ? acc / count : 0.0;
}

} // namespace motiontrack::eval
