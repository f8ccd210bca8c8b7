// The VOT supervised protocol and the paper's motion metrics.
//
// Each target is initialised on its first annotated frame; a frame where the
// output's IoU with the ground truth is 0, or where the tracker has given
// the target up (removed it as lost), is a failure, and the target is
// re-initialised 5 processed frames later. Accuracy is the mean IoU over a
// sequence's frames, leaving out the 10 frames after each
// (re)initialisation, and a summary averages it over sequences (per target
// for a MOT clip), as VOT does; a target with no frame left after the
// burn-in counts with its tracked frames' mean overlap rather than 0. For many targets the
// frame-pooled accuracy (every scored target-frame alike) is the one to
// judge by: a short track then weighs what its frames weigh. With
// --stride N only every Nth frame is processed and every count above is in
// processed frames.
//
// Motion metrics, on frames whose previous processed frame was tracked:
// pos_err = |predicted centre (before detection) − true centre|, out_err =
// |output centre − true centre|, pos_err_zero_velocity = |previous output
// centre − true centre|; velocity error compares the predicted displacement
// (predicted − previous output) with the true one (Euclidean, cosine,
// magnitude difference).
//
// Presence (VOT long-term's view of out-of-view frames): on every processed
// frame of a target's life where it is tracked, the tracker's own "in view"
// (tracking, not coasting) against the ground truth's (a box, or a NaN row):
// precision, recall and F-score of "in view".
//
// id_swaps (many targets): a scored target-frame whose output overlaps
// another annotated target better than its own (IoU >= 0.5 with the other,
// and more than with its own): the tracker is following a look-alike.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipeline/eval/eval_tracker.h"
#include "pipeline/eval/sequence.h"

namespace motiontrack::eval {

struct Segment {
  std::vector<double> overlaps; // per processed frame after the (re)initialisation
  bool failed = false;          // ended by a failure (padded with zeros for EAO)
};

struct Mean {
  double sum = 0;
  long n = 0;
  void add(double v) { sum += v, ++n; }
  void merge(const Mean& o) { sum += o.sum, n += o.n; }
  double value() const { return n ? sum / n : 0.0; }
};

struct Metrics {
  long frames = 0; // annotated processed frames within each target's life
  long failures = 0;
  long id_swaps = 0;
  // Presence: frames the tracker said in view / not, by whether the truth has a box.
  long shown_present = 0, shown_absent = 0, hidden_present = 0, hidden_absent = 0;
  Mean accuracy, pos_err, out_err, pos_err_zero_velocity, vel_err, vel_cos, vel_mag;
  double seconds = 0;     // time inside the tracker
  long target_frames = 0; // target updates inside that time
  std::vector<Segment> segments;
  // Per-sequence (or per-target) accuracies, averaged for a summary as VOT
  // does. A target with no frame left after the burn-ins counts with the
  // mean overlap of the frames it was tracked (burn-in included), and one
  // never tracked at all is not in it.
  Mean sequence_accuracy;
  Mean tracked_overlap; // every tracked frame's overlap, burn-in included

  void merge(const Metrics& o);
  nlohmann::json to_json() const;
};

// One point of the per-frame trace that --plot draws.
struct TracePoint {
  int frame;
  double pos_err, pos_err_zero_velocity;
};

// One scored frame of one target, for --trace.
struct FrameRecord {
  int frame, target;
  Box truth, output;
  cv::Point2d predicted;
  double confidence;
};

struct SequenceResult {
  std::string name;
  Metrics total;
  std::map<int, Metrics> per_target; // by ground-truth id
  std::vector<TracePoint> trace;     // the first target's
  std::vector<FrameRecord> records;  // every scored frame of every target
};

struct ProtocolOptions {
  int stride = 1;
  int reinit_gap = 5;
  int burn_in = 10;
  // Each (re)initialisation box moved by up to this many pixels in x and y
  // (uniform, seeded by sequence, target and frame, so runs repeat). A
  // sub-pixel jitter changes nothing a user would see; how far the figures
  // move under it is the noise floor of a comparison (BENCHMARKS.md).
  double init_jitter = 0;
  unsigned jitter_seed = 1;
};

using ProgressFn = std::function<void(size_t done, size_t total)>;

SequenceResult run_sequence(const Sequence& seq, EvalTracker& tracker, const ProtocolOptions& opts,
                            const ProgressFn& progress = {});

// VOT-2018 expected average overlap. Φ(Ns) is the mean, over segments, of
// the average overlap of a segment's first Ns frames, a failed segment
// padded with zeros and a segment that reached the end of its sequence
// counted only for Ns up to its length. EAO is the mean of Φ over Ns in
// [lo, hi]; VOT-2018 uses [100, 356]. Where no segment is that long (short
// sequences, large strides) the range is clipped to the longest segment, so
// the result stays defined; the range used is returned in `used`.
double expected_average_overlap(const std::vector<Segment>& segments, int lo, int hi,
                                std::pair<int, int>* used = nullptr);

} // namespace motiontrack::eval
