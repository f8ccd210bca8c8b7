#include "pipeline/eval/protocol.h"

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <optional>
#include <set>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "tests/synthetic_footage.h"
#include "tests/test_support.h"

namespace motiontrack::eval {
namespace {

// A scripted tracker (a mock, for the protocol's logic only): it reports
// the truth shifted by a fixed offset, except on frames where it is told to
// be somewhere else entirely.
class ScriptedTracker final : public EvalTracker {
public:
  ScriptedTracker(const Sequence& seq, std::set<int> lost) : seq_(seq), lost_(std::move(lost)) {}
  int add(const cv::Mat&, const Box&, double) override {
    ++adds;
    return next_++;
  }
  void remove(int id) override { ids_.erase(id), ++removes; }
  std::map<int, StepOutput> step(const cv::Mat&, double time) override {
    std::map<int, StepOutput> out;
    const int f = int(time);
    for (int id = 1; id < next_; ++id) {
      if (ids_.count(id))
        continue;
      const Box truth = *seq_.truth.begin()->second[f];
      Box b = truth;
      if (lost_.count(f))
        b.x += 1000; // no overlap at all
      out[id] = {b, truth.centre() + cv::Point2d(3, 4), 1.0};
    }
    return out;
  }
  int adds = 0, removes = 0;

private:
  const Sequence& seq_;
  std::set<int> lost_;
  std::set<int> ids_; // removed ids
  int next_ = 1;
};

// A target moving 2 px per frame to the right; every frame is one blank
// image on disk (the scripted tracker never looks at it).
Sequence straight_line(int frames) {
  // Per process: ctest runs the cases of this file side by side.
  const auto dir =
      motiontrack::test::scratch_dir() / ("motiontrack-protocol-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string blank = (dir / "blank.png").string();
  cv::imwrite(blank, cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(0)));
  Sequence s;
  s.name = "line";
  s.frame_size = {640, 480};
  s.frames.assign(frames, blank);
  for (int i = 0; i < frames; ++i)
    s.truth[1].push_back(Box{10.0 + 2 * i, 50, 20, 20});
  return s;
}

TEST(Protocol, CountsFailureAndReinitialisesFiveFramesLater) {
  const Sequence seq = straight_line(40);
  ScriptedTracker tracker(seq, {12});
  const SequenceResult r = run_sequence(seq, tracker, {});
  EXPECT_EQ(r.total.frames, 40);
  EXPECT_EQ(r.total.failures, 1);
  EXPECT_EQ(tracker.adds, 2); // frame 0, then frame 12 + 1 + 5 = 18
  EXPECT_EQ(tracker.removes, 1);
  // Accuracy: frames 11 (0 + 10 burn-in + 1) and 29..39 are scored, all IoU 1.
  EXPECT_DOUBLE_EQ(r.total.accuracy.value(), 1.0);
  EXPECT_EQ(r.total.accuracy.n, 1 + 11);
  // The scripted prediction is always 5 px off (3, 4).
  EXPECT_NEAR(r.total.pos_err.value(), 5.0, 1e-9);
  // Zero velocity: the truth moves 2 px per frame.
  EXPECT_NEAR(r.total.pos_err_zero_velocity.value(), 2.0, 1e-9);
  ASSERT_EQ(r.total.segments.size(), 2u);
  EXPECT_TRUE(r.total.segments[0].failed);
  EXPECT_FALSE(r.total.segments[1].failed);
}

// The initialisation boxes the protocol hands over (a mock, as above).
class InitRecorder final : public EvalTracker {
public:
  int add(const cv::Mat&, const Box& b, double) override {
    boxes.push_back(b);
    return int(boxes.size());
  }
  void remove(int) override {}
  std::map<int, StepOutput> step(const cv::Mat&, double) override { return {}; } // always lost
  std::vector<Box> boxes;
};

TEST(Protocol, InitJitterMovesEachStartBoxWithinItsBoundAndRepeats) {
  const Sequence seq = straight_line(60);
  const auto starts = [&](double jitter, unsigned seed) {
    InitRecorder t;
    ProtocolOptions o;
    o.init_jitter = jitter;
    o.jitter_seed = seed;
    run_sequence(seq, t, o);
    return t.boxes;
  };
  const auto plain = starts(0, 1), a = starts(0.25, 1), again = starts(0.25, 1),
             other = starts(0.25, 2);
  ASSERT_GE(plain.size(), 5u); // lost every frame: re-initialised again and again
  ASSERT_EQ(a.size(), plain.size());
  int moved = 0;
  for (size_t i = 0; i < plain.size(); ++i) {
    EXPECT_LE(std::abs(a[i].x - plain[i].x), 0.25);
    EXPECT_LE(std::abs(a[i].y - plain[i].y), 0.25);
    EXPECT_EQ(a[i].w, plain[i].w);
    EXPECT_EQ(a[i].h, plain[i].h);
    EXPECT_EQ(a[i].x, again[i].x); // seeded: the same run twice
    moved += a[i].x != plain[i].x;
  }
  EXPECT_EQ(moved, int(plain.size()));
  EXPECT_NE(a[0].x, other[0].x); // another seed, another shift
}

TEST(Protocol, StrideCountsProcessedFrames) {
  const Sequence seq = straight_line(30);
  ScriptedTracker tracker(seq, {});
  ProtocolOptions o;
  o.stride = 3;
  const SequenceResult r = run_sequence(seq, tracker, o);
  EXPECT_EQ(r.total.frames, 10);
  EXPECT_NEAR(r.total.pos_err_zero_velocity.value(), 6.0, 1e-9); // 2 px × 3 frames
}

TEST(Protocol, ExpectedAverageOverlapKnownAnswers) {
  // One segment that never fails, overlap 0.5 throughout: Φ = 0.5 everywhere.
  std::vector<Segment> s{{std::vector<double>(400, 0.5), false}};
  std::pair<int, int> used;
  EXPECT_NEAR(expected_average_overlap(s, 100, 356, &used), 0.5, 1e-12);
  EXPECT_EQ(used, std::make_pair(100, 356));
  // Add a segment that fails after 50 frames of overlap 1: padded with zeros,
  // its average over Ns frames is 50/Ns.
  s.push_back({std::vector<double>(50, 1.0), true});
  double expect = 0;
  for (int ns = 100; ns <= 356; ++ns)
    expect += (0.5 + 50.0 / ns) / 2;
  expect /= 257;
  EXPECT_NEAR(expected_average_overlap(s, 100, 356), expect, 1e-12);
  // Short sequences: the range is clipped to what the data covers.
  std::vector<Segment> shortest{{std::vector<double>(40, 0.8), false}};
  EXPECT_NEAR(expected_average_overlap(shortest, 100, 356, &used), 0.8, 1e-12);
  EXPECT_EQ(used, std::make_pair(1, 40));
}

// A tracker whose every output comes from a function of (tracker id, frame);
// nullopt: the tracker has given the target up (it is missing from step()).
class FunctionTracker final : public EvalTracker {
public:
  using Fn = std::function<std::optional<Box>(int id, int frame)>;
  explicit FunctionTracker(Fn fn) : fn_(std::move(fn)) {}
  int add(const cv::Mat&, const Box&, double) override {
    live_.insert(next_);
    return next_++;
  }
  void remove(int id) override { live_.erase(id); }
  std::map<int, StepOutput> step(const cv::Mat&, double time) override {
    std::map<int, StepOutput> out;
    for (const int id : live_)
      if (const auto b = fn_(id, int(time)))
        out[id] = {*b, std::nullopt, 1.0};
    return out;
  }

private:
  Fn fn_;
  std::set<int> live_;
  int next_ = 1;
};

TEST(Protocol, ATargetTheTrackerGaveUpIsAFailure) {
  const Sequence seq = straight_line(40);
  // Present until frame 15, then removed by the tracker (lost) for good.
  FunctionTracker tracker([&](int id, int f) -> std::optional<Box> {
    if (id == 1 && f >= 15)
      return std::nullopt;
    return seq.truth.at(1)[f];
  });
  const SequenceResult r = run_sequence(seq, tracker, {});
  EXPECT_EQ(r.total.failures, 1);
  ASSERT_EQ(r.total.segments.size(), 2u);
  EXPECT_TRUE(r.total.segments[0].failed);
}

// A tracker that reports the truth where there is one and its last box
// elsewhere, saying "in view" on the frames `shown` allows.
class PresenceTracker final : public EvalTracker {
public:
  PresenceTracker(const Sequence& seq, std::function<bool(int)> shown)
      : seq_(seq), shown_(std::move(shown)) {}
  int add(const cv::Mat&, const Box& b, double) override {
    last_ = b;
    return 1;
  }
  void remove(int) override {}
  std::map<int, StepOutput> step(const cv::Mat&, double time) override {
    const int f = int(time);
    if (const auto& t = seq_.truth.at(1)[size_t(f)])
      last_ = *t;
    StepOutput s{last_, std::nullopt, 1.0, shown_(f)};
    return {{1, s}};
  }

private:
  const Sequence& seq_;
  std::function<bool(int)> shown_;
  Box last_;
};

TEST(Protocol, OutOfViewFramesAreScoredByPresenceNotAsFailures) {
  Sequence seq = straight_line(40);
  for (int f = 20; f < 30; ++f)
    seq.truth[1][size_t(f)].reset(); // out of view
  // In view said on frames 1..24: right on 1..19, wrong on 20..24; out of
  // view said on 25..39: right on 25..29, wrong on 30..39.
  PresenceTracker tracker(seq, [](int f) { return f < 25; });
  const SequenceResult r = run_sequence(seq, tracker, {});
  EXPECT_EQ(r.total.failures, 0);
  EXPECT_EQ(r.total.frames, 30);
  EXPECT_EQ(r.total.shown_present, 19);
  EXPECT_EQ(r.total.shown_absent, 5);
  EXPECT_EQ(r.total.hidden_absent, 5);
  EXPECT_EQ(r.total.hidden_present, 10);
  const auto presence = r.total.to_json()["presence"];
  EXPECT_NEAR(presence["precision"].get<double>(), 19.0 / 24, 1e-12);
  EXPECT_NEAR(presence["recall"].get<double>(), 19.0 / 29, 1e-12);
}

TEST(Protocol, AFailedFrameIsNotAnIdSwap) {
  // Two targets 100 px apart; on frames 20..24 target 1's output sits on
  // target 2: no overlap with its own, so a failure, not a swap.
  Sequence seq = straight_line(40);
  for (int i = 0; i < 40; ++i)
    seq.truth[2].push_back(Box{10.0 + 2 * i, 150, 20, 20});
  seq.multi_target = true;
  FunctionTracker tracker([&](int id, int f) -> std::optional<Box> {
    // Tracker ids 1 and 2 start on frame 0 for ground-truth ids 1 and 2;
    // target 1's re-initialisation gets id 3.
    const int gt = id == 2 ? 2 : 1;
    if (gt == 1 && f >= 20 && f < 25)
      return seq.truth.at(2)[f];
    return seq.truth.at(gt)[f];
  });
  const SequenceResult r = run_sequence(seq, tracker, {});
  EXPECT_EQ(r.per_target.at(1).failures, 1);
  EXPECT_EQ(r.per_target.at(2).failures, 0);
  EXPECT_EQ(r.total.id_swaps, 0);
  // Target 2 is scored on frames 11..39; target 1 before its failure
  // (11..19) and after its re-initialisation on frame 26 (37..39).
  EXPECT_EQ(r.per_target.at(2).accuracy.n, 29);
  EXPECT_EQ(r.per_target.at(1).accuracy.n, 9 + 3);
}

TEST(Protocol, IdSwapIsCountedWhenTheOutputCoversAnotherTarget) {
  Sequence seq = straight_line(30);
  for (int i = 0; i < 30; ++i)
    seq.truth[2].push_back(Box{14.0 + 2 * i, 50, 20, 20}); // 4 px to the right of target 1
  seq.multi_target = true;
  FunctionTracker tracker([&](int id, int f) -> std::optional<Box> {
    if (id == 1 && f >= 12 && f < 16)
      return seq.truth.at(2)[f]; // on the other target, still overlapping its own
    return seq.truth.at(id)[f];
  });
  const SequenceResult r = run_sequence(seq, tracker, {});
  EXPECT_EQ(r.total.failures, 0);
  EXPECT_EQ(r.per_target.at(1).id_swaps, 4);
  EXPECT_EQ(r.per_target.at(2).id_swaps, 0);
  EXPECT_EQ(r.total.to_json()["id_swaps"], 4);
}

TEST(Protocol, ATargetShorterThanTheBurnInIsJudgedOnItsTrackedFrames) {
  // Target 2 lives 8 frames (shorter than the burn-in): nothing to score.
  Sequence seq = straight_line(30);
  seq.multi_target = true;
  for (int i = 0; i < 30; ++i)
    seq.truth[2].push_back(i < 8 ? std::optional<Box>(Box{300, 300, 20, 20}) : std::nullopt);
  FunctionTracker tracker([&](int id, int f) -> std::optional<Box> {
    if (id != 2)
      return seq.truth.at(1)[f];
    Box b = *seq.truth.at(2)[f];
    b.x += 10; // IoU 1/3
    return b;
  });
  const SequenceResult r = run_sequence(seq, tracker, {});
  EXPECT_EQ(r.per_target.at(2).accuracy.n, 0);
  // Target 1's IoU is 1 on every scored frame, target 2's 1/3 on the frames
  // it was tracked; a zero for target 2 would give 0.5.
  EXPECT_NEAR(r.total.to_json()["accuracy"].get<double>(), (1 + 1.0 / 3) / 2, 1e-12);
}

// The protocol on a folder of footage: the synthetic scene (40 frames) and
// davis_drift-chicane (52) when present.
class ProtocolOn : public ::testing::TestWithParam<std::string> {};
TEST_P(ProtocolOn, SmokeRunOnAShortFolder) {
  const Sequence seq = load_sequence(test::footage_dir(GetParam(), 1, 40));
  const int n = int(seq.frames.size());
  DetectorParams p;
  p.kind = DetectorKind::Ncc;
  std::shared_ptr<Detector> det = Detector::create(p);
  for (const std::string v : {"baseline", "full"}) {
    auto tracker = make_motiontrack(TrackerParams::variant(v), det);
    const SequenceResult r = run_sequence(seq, *tracker, {});
    EXPECT_EQ(r.total.frames, n) << v;
    EXPECT_GT(r.total.target_frames, n * 3 / 4) << v;
    EXPECT_GT(r.total.pos_err.n, n / 2) << v;
    const auto j = r.total.to_json();
    for (const char* key :
         {"frames", "failures", "failures_per_100", "accuracy", "eao", "pos_err", "out_err",
          "pos_err_zero_velocity", "vel_err", "vel_cos", "vel_mag", "fps"})
      EXPECT_TRUE(j.contains(key)) << key;
  }
}
MT_FOOTAGE_SUITE(ProtocolOn, "davis_drift-chicane");

} // namespace
} // namespace motiontrack::eval
