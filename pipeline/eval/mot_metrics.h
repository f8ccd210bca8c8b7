// The multi-object tracking metrics of a tracker's output against the
// ground truth, both as MOTChallenge records: CLEAR MOT (MOTA, MOTP, FP, FN,
// identity switches, fragmentations, mostly tracked / partially / mostly
// lost) and the identity measures (IDF1, IDP, IDR), computed the way
// py-motmetrics computes them, so that the figures compare with published
// ones:
// - a pair may match where its IoU is at least min_iou (distance 1 − IoU);
// - frame by frame, a match of the last frame is kept while it may still
//   match; the rest are matched by the Hungarian method (most matches, then
//   the least distance); a ground-truth id matched to another hypothesis
//   than before is an identity switch;
// - the identity measures from one global assignment of ground-truth ids to
//   hypothesis ids that maximises the frames they share.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pipeline/eval/sequence.h"

namespace motiontrack::eval {

// The counts a sequence gives; those of several sequences add up.
struct MotCounts {
  long frames = 0;
  long objects = 0;     // ground-truth boxes
  long predictions = 0; // hypothesis boxes
  long matches = 0;     // including switches
  long misses = 0, false_positives = 0, switches = 0, fragmentations = 0;
  double distance = 0; // sum of 1 − IoU over the matches
  int unique_objects = 0, mostly_tracked = 0, partially_tracked = 0, mostly_lost = 0;
  long id_true_positives = 0, id_false_positives = 0, id_false_negatives = 0;

  MotCounts& operator+=(const MotCounts& o);
};

struct MotSummary {
  MotCounts counts;
  double mota = 0, motp = 0; // MOTP as py-motmetrics reports it: the mean 1 − IoU of the matches
  double recall = 0, precision = 0;
  double idf1 = 0, idp = 0, idr = 0;
};

MotCounts mot_counts(const std::vector<MotRecord>& truth, const std::vector<MotRecord>& output,
                     double min_iou = 0.5);
MotSummary mot_summary(const MotCounts& counts);

// HOTA (Luiten et al., 2021) as TrackEval computes it: at each IoU threshold
// α of 0.05, 0.10, …, 0.95, frame by frame the pairs that maximise the
// global alignment score × IoU are matched where their IoU ≥ α; DetA =
// TP / (TP + FN + FP), AssA the mean over the TPs of their pair's
// TPA / (TPA + FNA + FPA), LocA the mean IoU of the TPs, HOTA = √(DetA·AssA);
// each averaged over the thresholds. Several sequences: their TP, FN and FP
// add up, AssA and LocA are weighted by TP.
struct HotaCounts {
  static constexpr int kThresholds = 19;
  std::array<double, kThresholds> tp{}, fn{}, fp{}, ass_a_sum{}, loc_a_sum{};
  HotaCounts& operator+=(const HotaCounts& o);
};

struct HotaSummary {
  double hota = 0, det_a = 0, ass_a = 0, loc_a = 0;
};

HotaCounts hota_counts(const std::vector<MotRecord>& truth, const std::vector<MotRecord>& output);
HotaSummary hota_summary(const HotaCounts& counts);



} // namespace motiontrack::eval
