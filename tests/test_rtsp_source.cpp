// RTSP end to end with real components: GStreamer's RTSP server on
// 127.0.0.1 encodes a folder of footage to H.264 as it streams it (the
// synthetic scene written at test time, and otb_crossing when ../shared
// has it); the live pipeline reads it through OpenCV's FFmpeg backend, as it
// would a camera.
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "pipeline/eval/sequence.h"
#include "pipeline/live/live_pipeline.h"
#include "rtsp_test_server.h"
#include "tests/synthetic_footage.h"

namespace motiontrack {

namespace {

class FrameLog final : public TrackSink {
public:
  void on_frame(const FrameTracks& f) override {
    std::lock_guard lock(mu_);
    FrameTracks c = f;
    c.frame = cv::Mat();
    frames_.push_back(std::move(c));
  }
  std::vector<FrameTracks> frames() {
    std::lock_guard lock(mu_);
    return frames_;
  }
  size_t size() {
    std::lock_guard lock(mu_);
    return frames_.size();
  }

private:
  std::mutex mu_;
  std::vector<FrameTracks> frames_;
};

using test::wait_for;

DetectorParams nanotrack(const std::string& dir) {
  DetectorParams d;
  d.kind = DetectorKind::NanoTrackV2;
  d.model_dir = dir;
  return d;
}

StreamParams rtsp_stream(const std::string& url, const Box& box) {
  StreamParams s;
  s.id = "cam";
  s.source.uri = url;
  s.source.open_timeout_s = 3;
  s.source.read_timeout_s = 1;
  s.reconnect.initial_s = 0.2;
  s.reconnect.max_s = 1;
  s.targets.push_back({box, "car"});
  return s;
}

class RtspSource : public ::testing::TestWithParam<std::string> {};

// The synthetic targets move at a walker's 3 px per frame here (otb_crossing's
// pedestrians move about 1), not the scene's default 5: a live source drops
// frames while the first detections warm up, and the test compares the
// server with an offline run, which should not hinge on one long jump.
constexpr double kWalkingSpeed = 3.0;

} // namespace

TEST_P(RtspSource, TracksOverRtspAgreeWithTheOfflineTracker) {
  const std::string dir = test::footage_dir(GetParam(), 1, 120, kWalkingSpeed);
  MT_REQUIRE_MODEL(model, "nanotrack-v2");
  const eval::Sequence seq = eval::load_sequence(dir);
  test::RtspTestServer rtsp(dir, test::free_port());
  const std::string err = rtsp.start();
  ASSERT_TRUE(err.empty()) << err;

  LivePipelineParams lp;
  lp.workers = 2;
  const TrackerParams tp = TrackerParams::variant("full");
  LivePipeline p(lp, tp, nanotrack(model), {rtsp_stream(rtsp.url(), *seq.truth.at(1)[0])});
  auto log = std::make_shared<FrameLog>();
  p.add_sink(log);
  p.start();
  // The footage is 120 frames at 25 fps; then the server ends the stream.
  const int64_t last = int64_t(seq.frames.size()) - 1;
  wait_for([&] { return !log->frames().empty() && log->frames().back().sequence >= last; }, 30);
  p.stop();
  const auto frames = log->frames();
  ASSERT_GT(frames.size(), 80u) << "most frames arrive (live: a few may be dropped)";
  EXPECT_EQ(p.status()[0].kind, SourceKind::Rtsp);
  EXPECT_EQ(frames[0].frame_size, seq.frame_size);

  // The offline tracker on exactly the frames the server processed, at the
  // same times, from the original JPEGs.
  auto detector = std::shared_ptr<Detector>(Detector::create(nanotrack(model)));
  StreamTracker offline(tp, detector);
  const double fps = 25;
  // A live source may drop the first frame or two while the first template
  // is made; the server then starts its target on the first frame it
  // processed, with the configured box, and so does the offline tracker.
  const int64_t first = frames[0].sequence;
  ASSERT_LE(first, 5) << "the RTSP stream starts at the sequence's first images";
  offline.add_target(seq.load_frame(size_t(first)), *seq.truth.at(1)[0], frames[0].media_s * fps);
  double iou_sum = 0, truth_sum = 0;
  int n = 0;
  for (size_t i = 1; i < frames.size(); ++i) {
    const size_t image = size_t(frames[i].sequence);
    if (image >= seq.frames.size())
      break;
    const FrameResult off = offline.process(seq.load_frame(image), frames[i].media_s * fps);
    ASSERT_EQ(frames[i].tracks.size(), 1u);
    iou_sum += iou(frames[i].tracks[0].result.box, off.targets[0].box);
    truth_sum += iou(frames[i].tracks[0].result.box, *seq.truth.at(1)[image]);
    if (getenv("MT_DEBUG")) {
      const Box &b = frames[i].tracks[0].result.box, &o = off.targets[0].box,
                &g = *seq.truth.at(1)[image];
      std::printf(
          "seq %ld t %.2f srv %.0f,%.0f,%.0f,%.0f off %.0f,%.0f,%.0f,%.0f gt %.0f,%.0f,%.0f,%.0f\n",
          long(image), frames[i].media_s * fps, b.x, b.y, b.w, b.h, o.x, o.y, o.w, o.h, g.x, g.y,
          g.w, g.h);
    }
    ++n;
  }
  ASSERT_GT(n, 80);
  EXPECT_GT(iou_sum / n, 0.75) << "mean IoU, server over RTSP vs offline";
  EXPECT_GT(truth_sum / n, 0.5) << "mean IoU, server over RTSP vs ground truth";
  std::printf("RTSP vs offline: mean IoU %.3f over %d frames (%zu dropped); vs truth %.3f\n",
              iou_sum / n, n, size_t(p.status()[0].dropped), truth_sum / n);
}

TEST_P(RtspSource, UdpTransportDeliversFramesToo) {
  const std::string dir = test::footage_dir(GetParam(), 1, 120, kWalkingSpeed);
  MT_REQUIRE_MODEL(model, "nanotrack-v2");
  const eval::Sequence seq = eval::load_sequence(dir);
  test::RtspTestServer rtsp(dir, test::free_port());
  ASSERT_EQ(rtsp.start(), "");
  StreamParams sp = rtsp_stream(rtsp.url(), *seq.truth.at(1)[0]);
  sp.source.rtsp_transport = "udp";
  LivePipelineParams lp;
  lp.workers = 2;
  LivePipeline p(lp, TrackerParams::variant("full"), nanotrack(model), {sp});
  auto log = std::make_shared<FrameLog>();
  p.add_sink(log);
  p.start();
  EXPECT_TRUE(wait_for([&] { return log->size() >= 50; }, 20)) << "no frames over RTP/UDP";
  p.stop();
  const auto frames = log->frames();
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames[0].frame_size, seq.frame_size);
  double truth = 0;
  int n = 0;
  for (const auto& f : frames)
    if (size_t(f.sequence) < seq.frames.size() && f.sequence > 0) {
      truth += iou(f.tracks[0].result.box, *seq.truth.at(1)[size_t(f.sequence)]);
      ++n;
    }
  ASSERT_GT(n, 0);
  EXPECT_GT(truth / n, 0.5) << "mean IoU against the ground truth over RTP/UDP";
}

TEST_P(RtspSource, ReconnectsAfterTheServerDiesAndKeepsTrackIds) {
  const std::string dir = test::footage_dir(GetParam(), 1, 120, kWalkingSpeed);
  MT_REQUIRE_MODEL(model, "nanotrack-v2");
  const eval::Sequence seq = eval::load_sequence(dir);
  const int port = test::free_port();
  auto rtsp = std::make_unique<test::RtspTestServer>(dir, port);
  ASSERT_EQ(rtsp->start(1, /*loop=*/true), "");

  LivePipelineParams lp;
  lp.workers = 2;
  LivePipeline p(lp, TrackerParams::variant("full"), nanotrack(model),
                 {rtsp_stream(rtsp->url(), *seq.truth.at(1)[0])});
  auto log = std::make_shared<FrameLog>();
  p.add_sink(log);
  p.start();
  ASSERT_TRUE(wait_for([&] { return log->size() >= 30; }, 20)) << "no frames over RTSP";

  // The camera dies mid-stream...
  rtsp->kill();
  const int64_t last_before = log->frames().back().sequence;
  const size_t count_before = log->size();
  ASSERT_TRUE(wait_for([&] { return p.status()[0].state == StreamState::Reconnecting; }, 10))
      << "the loss was not noticed";
  // ... and comes back on the same port, its picture where it left off.
  // (Not where it would be by now: how long the restart takes depends on
  // the machine's load, and a target that moved on meanwhile is a test of
  // re-detection, not of the reconnect.)
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // (The clip loops: on a slow machine the camera may have gone round it.)
  const int resume = int(last_before + 2) % int(seq.frames.size());
  rtsp = std::make_unique<test::RtspTestServer>(dir, port);
  ASSERT_EQ(rtsp->start(resume, /*loop=*/true), "");
  ASSERT_TRUE(wait_for([&] { return log->size() >= count_before + 20; }, 20))
      << "tracking did not resume after the server came back";
  p.stop();

  const StreamStatus st = p.status()[0];
  EXPECT_EQ(st.reconnects, 1u);
  const auto frames = log->frames();
  for (size_t i = 1; i < frames.size(); ++i)
    EXPECT_EQ(frames[i].index, frames[i - 1].index + 1) << "processed frames stay in order";
  // The same target, with the same id, before and after the gap.
  for (const auto& f : frames) {
    ASSERT_EQ(f.tracks.size(), 1u);
    EXPECT_EQ(f.tracks[0].id, 1);
  }
  // The time gap is kept: one step between processed frames spans the
  // outage. The frames after it are those of the reconnected camera (by
  // time, not by frame number: a looping camera numbers from its start).
  size_t gap = 1;
  for (size_t i = 1; i < frames.size(); ++i)
    if (frames[i].media_s - frames[i - 1].media_s > frames[gap].media_s - frames[gap - 1].media_s)
      gap = i;
  ASSERT_LT(gap, frames.size());
  EXPECT_GT(frames[gap].media_s - frames[gap - 1].media_s, 0.5);
  // Tracked again after the gap: most frames since the reconnect are
  // detections, not coasting, and the target is never lost. (Not "the last
  // frame": CI met one coasting last frame on a loaded machine, where the
  // camera resumes further from where the target was.)
  size_t after = 0, tracking = 0;
  for (size_t i = gap; i < frames.size(); ++i) {
    ++after;
    tracking += frames[i].tracks[0].result.state == TrackState::Tracking;
    EXPECT_NE(frames[i].tracks[0].result.state, TrackState::Lost);
  }
  ASSERT_GT(after, 0u);
  EXPECT_GE(double(tracking) / double(after), 0.8) << tracking << " of " << after;
}

MT_FOOTAGE_SUITE(RtspSource, "otb_crossing");

} // namespace motiontrack
