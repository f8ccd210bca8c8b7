// The MOT metrics (pipeline/eval/mot_metrics.h): hand-made cases whose
// answers follow from the definitions, and py-motmetrics' own expectations
// on TUD-Campus and TUD-Stadtmitte (its test_motchallenge_files), read from
// $MOTIONTRACK_MOTMETRICS_DATA (a folder holding TUD-Campus/ and
// TUD-Stadtmitte/, each with gt.txt and test.txt); skipped with the reason
// when that is not given.
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "pipeline/common/assignment.h"
#include "pipeline/eval/mot_metrics.h"

namespace motiontrack::eval {
namespace {

MotRecord rec(int frame, int id, double x, double y = 0, double w = 10, double h = 10) {
  MotRecord r;
  r.frame = frame;
  r.id = id;
  r.box = {x, y, w, h};
  return r;
}

TEST(MinCostAssignment, MostPairsFirstThenTheLeastCost) {
  const double no = std::numeric_limits<double>::quiet_NaN();
  // Row 0 could take column 0 cheaply, but then row 1 (column 0 only) would
  // go unpaired: two pairs beat one cheaper pair.
  const std::vector<int> a = min_cost_assignment({0.1, 0.4, 0.2, no}, 2, 2);
  EXPECT_EQ(a, (std::vector<int>{1, 0}));
  // More rows than columns; a row with no possible pair stays unpaired.
  const std::vector<int> b = min_cost_assignment({no, 0.3, 0.5, no}, 2, 1 + 1);
  EXPECT_EQ(b, (std::vector<int>{1, 0}));
  const std::vector<int> c = min_cost_assignment({no, no, 0.2}, 3, 1);
  EXPECT_EQ(c, (std::vector<int>{-1, -1, 0}));
}

TEST(MotMetrics, APerfectOutputScoresOne) {
  std::vector<MotRecord> truth;
  for (int f = 1; f <= 5; ++f)
    truth.push_back(rec(f, 1, 10 * f)), truth.push_back(rec(f, 2, 100 + 10 * f));
  const MotSummary s = mot_summary(mot_counts(truth, truth));
  EXPECT_DOUBLE_EQ(s.mota, 1.0);
  EXPECT_DOUBLE_EQ(s.motp, 0.0);
  EXPECT_DOUBLE_EQ(s.idf1, 1.0);
  EXPECT_EQ(s.counts.switches, 0);
  EXPECT_EQ(s.counts.mostly_tracked, 2);
}

// One object, followed by output id 7 for three frames, then by id 8 for
// three: one switch; the global assignment keeps 7 (or 8) for three frames.
TEST(MotMetrics, AnIdentitySwitchIsCountedOnceAndHalvesTheIdentityScore) {
  std::vector<MotRecord> truth, out;
  for (int f = 1; f <= 6; ++f) {
    truth.push_back(rec(f, 1, 10 * f));
    out.push_back(rec(f, f <= 3 ? 7 : 8, 10 * f));
  }
  const MotSummary s = mot_summary(mot_counts(truth, out));
  EXPECT_EQ(s.counts.switches, 1);
  EXPECT_EQ(s.counts.matches, 6);
  EXPECT_NEAR(s.mota, 1 - 1.0 / 6, 1e-12);
  EXPECT_EQ(s.counts.id_true_positives, 3);
  EXPECT_NEAR(s.idf1, 0.5, 1e-12);
}

// Tracked, lost for two frames (output far away: a miss and a false
// positive each), tracked again: one fragmentation, and IoU below 0.5 is
// no match.
TEST(MotMetrics, AGapInATrackIsAFragmentation) {
  std::vector<MotRecord> truth, out;
  for (int f = 1; f <= 6; ++f) {
    truth.push_back(rec(f, 1, 0));
    out.push_back(rec(f, 5, f == 3 || f == 4 ? 6 : 0)); // IoU 4×10/(160) = 0.25 when moved
  }
  const MotSummary s = mot_summary(mot_counts(truth, out));
  EXPECT_EQ(s.counts.fragmentations, 1);
  EXPECT_EQ(s.counts.misses, 2);
  EXPECT_EQ(s.counts.false_positives, 2);
  EXPECT_EQ(s.counts.switches, 0);
  EXPECT_EQ(s.counts.partially_tracked, 1); // 4 of 6 frames
}

// HOTA's own definitions: a perfect output scores 1; one object followed
// by two ids, each for half its frames at IoU 1, is detected perfectly
// (DetA 1) and associated by half (each TP's pair: TPA 3, FNA 3, FPA 0), so
// HOTA = √0.5.
TEST(Hota, APerfectOutputAndAHalfAssociatedOne) {
  std::vector<MotRecord> truth, split;
  for (int f = 1; f <= 6; ++f) {
    truth.push_back(rec(f, 1, 10 * f));
    split.push_back(rec(f, f <= 3 ? 7 : 8, 10 * f));
  }
  const HotaSummary perfect = hota_summary(hota_counts(truth, truth));
  EXPECT_NEAR(perfect.hota, 1, 1e-12);
  EXPECT_NEAR(perfect.loc_a, 1, 1e-12);
  const HotaSummary half = hota_summary(hota_counts(truth, split));
  EXPECT_NEAR(half.det_a, 1, 1e-12);
  EXPECT_NEAR(half.ass_a, 0.5, 1e-12);
  EXPECT_NEAR(half.hota, std::sqrt(0.5), 1e-12);
}

// A box shifted to IoU 0.6 matches at the thresholds up to 0.6 (12 of 19)
// and is a miss and a false positive above: DetA is the mean of 1 (12
// times) and 0 (7 times), AssA 1 where matched (0 elsewhere), LocA 0.6.
TEST(Hota, ALooseBoxCountsOnlyAtTheThresholdsItPasses) {
  std::vector<MotRecord> truth{rec(1, 1, 0, 0, 10, 10)};
  // Width 10 shifted by 2.5: intersection 75, union 125, IoU 0.6.
  std::vector<MotRecord> out{rec(1, 4, 2.5, 0, 10, 10)};
  const HotaSummary s = hota_summary(hota_counts(truth, out));
  EXPECT_NEAR(s.det_a, 12.0 / 19, 1e-12);
  EXPECT_NEAR(s.ass_a, 12.0 / 19, 1e-12);
  EXPECT_NEAR(s.hota, 12.0 / 19, 1e-12);
  EXPECT_NEAR(s.loc_a, (12 * 0.6 + 7 * 1.0) / 19, 1e-9); // TrackEval: 1 where nothing matched
}

// py-motmetrics' test_motchallenge_files: IDF1, IDP, IDR, Rcll, Prcn, GT, MT,
// PT, ML, FP, FN, IDs, FM, MOTA, MOTP for each sequence and overall.
TEST(MotMetrics, ReproducesPyMotmetricsOnTudCampusAndStadtmitte) {
  const char* dir = std::getenv("MOTIONTRACK_MOTMETRICS_DATA");
  if (!dir || !std::filesystem::exists(std::string(dir) + "/TUD-Campus/gt.txt"))
    GTEST_SKIP() << "MOTIONTRACK_MOTMETRICS_DATA (TUD-Campus/, TUD-Stadtmitte/ of py-motmetrics' "
                    "motmetrics/data) is not given";
  struct Expected {
    double idf1, idp, idr, rcll, prcn;
    int gt, mt, pt, ml;
    long fp, fn, ids, fm;
    double mota, motp;
  };
  const Expected campus{0.557659, 0.729730, 0.451253, 0.582173, 0.941441, 8,        1,       6,
                        1,        13,       150,      7,        7,        0.526462, 0.277201};
  const Expected stadtmitte{0.644619, 0.819760, 0.531142, 0.608997, 0.939920, 10,       5,       4,
                            1,        45,       452,      7,        6,        0.564014, 0.345904};
  const Expected overall{0.624296, 0.799176, 0.512211, 0.602640, 0.940268, 18,       6,       10,
                         2,        58,       602,      14,       13,       0.555116, 0.330177};
  const auto check = [](const MotSummary& s, const Expected& e, const std::string& name) {
    EXPECT_NEAR(s.idf1, e.idf1, 1e-3) << name;
    EXPECT_NEAR(s.idp, e.idp, 1e-3) << name;
    EXPECT_NEAR(s.idr, e.idr, 1e-3) << name;
    EXPECT_NEAR(s.recall, e.rcll, 1e-3) << name;
    EXPECT_NEAR(s.precision, e.prcn, 1e-3) << name;
    EXPECT_EQ(s.counts.unique_objects, e.gt) << name;
    EXPECT_EQ(s.counts.mostly_tracked, e.mt) << name;
    EXPECT_EQ(s.counts.partially_tracked, e.pt) << name;
    EXPECT_EQ(s.counts.mostly_lost, e.ml) << name;
    EXPECT_EQ(s.counts.false_positives, e.fp) << name;
    EXPECT_EQ(s.counts.misses, e.fn) << name;
    EXPECT_EQ(s.counts.switches, e.ids) << name;
    EXPECT_EQ(s.counts.fragmentations, e.fm) << name;
    EXPECT_NEAR(s.mota, e.mota, 1e-3) << name;
    EXPECT_NEAR(s.motp, e.motp, 1e-3) << name;
  };
  MotCounts all;
  for (const auto& [name, expected] : {std::pair{std::string("TUD-Campus"), campus},
                                       std::pair{std::string("TUD-Stadtmitte"), stadtmitte}}) {
    const std::string base = std::string(dir) + "/" + name + "/";
    const MotCounts c =
        mot_counts(read_mot_file(base + "gt.txt"), read_mot_file(base + "test.txt"));
    check(mot_summary(c), expected, name);
    all += c;
  }
  check(mot_summary(all), overall, "overall");
}

} // namespace
} // namespace motiontrack::eval
