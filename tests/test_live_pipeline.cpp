// The live stage pipeline end to end on real frames (the synthetic scene,
// image folders and video files written here): order, backpressure, drops,
// determinism across worker counts, many streams at once, the runtime
// target API with its refusals, and faults that must not stop the others.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "pipeline/live/live_pipeline.h"
#include "pipeline/live/sources/image_header.h"
#include "pipeline/live/stream_capture.h"
#include "tests/synthetic_footage.h"
#include "tests/test_support.h"

namespace motiontrack {

namespace {

namespace fs = std::filesystem;

// Collects what the pipeline publishes (on its publish thread).
class CollectingSink final : public TrackSink {
public:
  void on_frame(const FrameTracks& f) override {
    std::lock_guard lock(mu_);
    FrameTracks copy = f;
    copy.frame = cv::Mat(); // the pixels are not needed here
    frames_[f.stream_id].push_back(std::move(copy));
  }
  void on_status(const StreamStatus& s) override {
    std::lock_guard lock(mu_);
    states_[s.id].push_back(s.state);
  }
  std::vector<FrameTracks> frames(const std::string& id) {
    std::lock_guard lock(mu_);
    return frames_[id];
  }
  std::vector<StreamState> states(const std::string& id) {
    std::lock_guard lock(mu_);
    return states_[id];
  }
  void on_stream_removed(const std::string& id) override {
    std::lock_guard lock(mu_);
    removed_.push_back(id);
  }
  std::vector<std::string> removed() {
    std::lock_guard lock(mu_);
    return removed_;
  }

private:
  std::mutex mu_;
  std::map<std::string, std::vector<FrameTracks>> frames_;
  std::map<std::string, std::vector<StreamState>> states_;
  std::vector<std::string> removed_;
};

// As the server runs by default: the pipeline is the parallelism, OpenCV's
// own thread pool stays out of the way (and out of ThreadSanitizer's, which
// cannot see inside the uninstrumented TBB).
const bool kOneOpenCvThread = (cv::setNumThreads(1), true);

// NanoTrack when its models are there, else the model-free NCC detector;
// MOTIONTRACK_TEST_DETECTOR=ncc forces NCC (the TSan run: our own code on
// both sides of every hand-over, none of it inside uninstrumented OpenCV DNN).
DetectorParams detector_for_tests(bool prefer_model = true) {
  DetectorParams d;
  const std::string model = test::model_dir("nanotrack-v2");
  const char* forced = std::getenv("MOTIONTRACK_TEST_DETECTOR");
  if (forced && std::string(forced) == "ncc")
    prefer_model = false;
  if (prefer_model && !model.empty()) {
    d.kind = DetectorKind::NanoTrackV2;
    d.model_dir = model;
  } else {
    d.kind = DetectorKind::Ncc;
  }
  return d;
}

StreamParams synthetic_stream(const std::string& id, int frames, int targets, uint32_t seed,
                              bool realtime = false) {
  StreamParams s;
  s.id = id;
  s.source.uri = "synthetic";
  s.source.realtime = realtime;
  s.source.synthetic.frames = frames;
  s.source.synthetic.targets = targets;
  s.source.synthetic.seed = seed;
  const SyntheticScene scene(s.source.synthetic);
  for (const Box& b : scene.truth(0))
    s.targets.push_back({b, "t"});
  return s;
}

struct PipelineRun {
  std::shared_ptr<CollectingSink> sink = std::make_shared<CollectingSink>();
  std::unique_ptr<LivePipeline> pipeline;
};

PipelineRun run_to_end(const LivePipelineParams& lp, const std::vector<StreamParams>& streams,
                       const DetectorParams& det, double timeout_s = 120) {
  PipelineRun r;
  r.pipeline = std::make_unique<LivePipeline>(lp, TrackerParams::variant("full"), det, streams);
  r.pipeline->add_sink(r.sink);
  r.pipeline->start();
  EXPECT_TRUE(r.pipeline->wait_until_done(timeout_s)) << "the pipeline did not drain";
  r.pipeline->stop();
  return r;
}

const TrackRecord* find_track(const FrameTracks& f, int id) {
  for (const auto& t : f.tracks)
    if (t.id == id)
      return &t;
  return nullptr;
}

} // namespace

TEST(LivePipeline, RecordedSourceProcessesEveryFrameInOrderAndTracks) {
  LivePipelineParams lp;
  lp.workers = 2;
  const StreamParams sp = synthetic_stream("s", 60, 3, 11);
  PipelineRun r = run_to_end(lp, {sp}, detector_for_tests());
  const auto frames = r.sink->frames("s");
  ASSERT_EQ(frames.size(), 60u) << "a recorded source is not dropped from (backpressure)";
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].sequence, int64_t(i));
    EXPECT_EQ(frames[i].index, int64_t(i));
    EXPECT_GE(frames[i].publish_ns, frames[i].capture_ns);
  }
  const StreamStatus st = r.pipeline->status()[0];
  EXPECT_EQ(st.state, StreamState::Ended);
  EXPECT_EQ(st.dropped, 0u);
  EXPECT_EQ(st.processed, 60u);
  // The tracks follow the scene's true boxes.
  const SyntheticScene scene(sp.source.synthetic);
  double iou_sum = 0;
  int n = 0;
  for (const auto& f : frames) {
    const auto truth = scene.truth(int(f.sequence));
    for (int id = 1; id <= 3; ++id)
      if (const TrackRecord* t = find_track(f, id)) {
        iou_sum += iou(t->result.box, truth[id - 1]);
        ++n;
      }
  }
  EXPECT_EQ(n, 180) << "3 targets on every frame";
  EXPECT_GT(iou_sum / n, 0.6);
}

TEST(LivePipeline, SameTracksThroughOneWorkerAndThree) {
  const StreamParams a = synthetic_stream("a", 40, 4, 5);
  const StreamParams b = synthetic_stream("b", 40, 2, 6);
  LivePipelineParams one, three;
  one.workers = 1;
  three.workers = 3;
  PipelineRun r1 = run_to_end(one, {a, b}, detector_for_tests());
  PipelineRun r3 = run_to_end(three, {a, b}, detector_for_tests());
  for (const char* id : {"a", "b"}) {
    const auto f1 = r1.sink->frames(id), f3 = r3.sink->frames(id);
    ASSERT_EQ(f1.size(), 40u);
    ASSERT_EQ(f1.size(), f3.size());
    for (size_t i = 0; i < f1.size(); ++i) {
      ASSERT_EQ(f1[i].tracks.size(), f3[i].tracks.size());
      for (size_t j = 0; j < f1[i].tracks.size(); ++j) {
        const TargetResult &x = f1[i].tracks[j].result, &y = f3[i].tracks[j].result;
        EXPECT_EQ(f1[i].tracks[j].id, f3[i].tracks[j].id);
        EXPECT_EQ(x.box.x, y.box.x) << id << " frame " << i << " track " << j;
        EXPECT_EQ(x.box.y, y.box.y);
        EXPECT_EQ(x.box.w, y.box.w);
        EXPECT_EQ(x.box.h, y.box.h);
        EXPECT_EQ(x.confidence, y.confidence);
        EXPECT_EQ(x.state, y.state);
      }
    }
  }
}

// A folder of footage (the synthetic scene, and otb_crossing when present)
// through one worker and through three: the same boxes on every frame.
class LivePipelineOn : public ::testing::TestWithParam<std::string> {};
TEST_P(LivePipelineOn, SameTracksThroughOneWorkerAndThree) {
  const std::string dir = test::footage_dir(GetParam(), 1, 60);
  StreamParams s;
  s.id = "footage";
  s.source.uri = dir;
  std::ifstream gt(fs::path(dir) / "groundtruth.txt");
  Box b;
  char comma;
  ASSERT_TRUE(gt >> b.x >> comma >> b.y >> comma >> b.w >> comma >> b.h);
  s.targets.push_back({b, "pedestrian"});
  size_t frames = 1;
  for (std::string line; std::getline(gt >> std::ws, line);)
    ++frames;
  LivePipelineParams one, three;
  one.workers = 1;
  three.workers = 3;
  PipelineRun r1 = run_to_end(one, {s}, detector_for_tests());
  PipelineRun r3 = run_to_end(three, {s}, detector_for_tests());
  const auto f1 = r1.sink->frames("footage"), f3 = r3.sink->frames("footage");
  ASSERT_EQ(f1.size(), frames);
  ASSERT_EQ(f3.size(), frames);
  for (size_t i = 0; i < f1.size(); ++i) {
    ASSERT_EQ(f1[i].tracks.size(), 1u);
    ASSERT_EQ(f3[i].tracks.size(), 1u);
    const Box &x = f1[i].tracks[0].result.box, &y = f3[i].tracks[0].result.box;
    EXPECT_TRUE(x.x == y.x && x.y == y.y && x.w == y.w && x.h == y.h) << "frame " << i;
  }
}
MT_FOOTAGE_SUITE(LivePipelineOn, "otb_crossing");

// Four streams of four targets through every stage at once; the TSan build
// of this test is what checks the pipeline for races (NCC keeps it quick).
TEST(LivePipeline, FourStreamsOfFourTargets) {
  LivePipelineParams lp;
  lp.workers = 3;
  std::vector<StreamParams> streams;
  for (int i = 0; i < 4; ++i)
    streams.push_back(synthetic_stream("s" + std::to_string(i), 25, 4, 20 + i));
  PipelineRun r = run_to_end(lp, streams, detector_for_tests(false));
  for (const auto& s : streams) {
    const auto frames = r.sink->frames(s.id);
    ASSERT_EQ(frames.size(), 25u) << s.id;
    for (size_t i = 0; i < frames.size(); ++i) {
      EXPECT_EQ(frames[i].sequence, int64_t(i)) << s.id;
      EXPECT_EQ(frames[i].tracks.size(), 4u) << s.id;
    }
  }
}

TEST(LivePipeline, LiveSourceDropsStaleFramesAndKeepsTheTrueTimeGap) {
  LivePipelineParams lp;
  lp.workers = 1;
  // A camera at 400 fps with 3 targets is far more than one worker keeps up
  // with: stale frames must be dropped, never queued.
  StreamParams sp = synthetic_stream("cam", 300, 3, 3, /*realtime=*/true);
  sp.source.fps = 400;
  PipelineRun r = run_to_end(lp, {sp}, detector_for_tests());
  const auto frames = r.sink->frames("cam");
  const StreamStatus st = r.pipeline->status()[0];
  EXPECT_GT(st.dropped, 0u);
  EXPECT_EQ(st.captured, st.processed + st.dropped) << "every frame is processed or counted";
  EXPECT_EQ(frames.size(), st.processed);
  bool gap = false;
  for (size_t i = 1; i < frames.size(); ++i) {
    ASSERT_GT(frames[i].sequence, frames[i - 1].sequence);
    gap = gap || frames[i].sequence > frames[i - 1].sequence + 1;
    // The motion model's clock is the frames' own, so a drop is a longer step.
    EXPECT_NEAR(frames[i].media_s, double(frames[i].sequence) / 400.0, 1e-9);
  }
  EXPECT_TRUE(gap);
}

TEST(LivePipeline, RuntimeTargetApiAddsRemovesAndRefuses) {
  LivePipelineParams lp;
  lp.workers = 2;
  lp.max_targets_per_stream = 2;
  StreamParams sp = synthetic_stream("cam", 300, 1, 9, /*realtime=*/true);
  sp.source.loop = true;
  LivePipeline p(lp, TrackerParams::variant("full"), detector_for_tests(false), {sp});
  auto sink = std::make_shared<CollectingSink>();
  p.add_sink(sink);
  p.start();
  // Refused before the first frame: its size is not known yet, or at once.
  // (Up to 30 s: on a loaded 2-core machine the first frame can take seconds.)
  for (int i = 0; i < 1500 && p.status()[0].size.width == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(p.status()[0].size, cv::Size(640, 480));

  const auto refused = [&](std::future<AddTargetResult> f, const std::string& part) {
    ASSERT_EQ(f.wait_for(std::chrono::seconds(5)), std::future_status::ready);
    const AddTargetResult r = f.get();
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find(part), std::string::npos) << r.error;
  };
  refused(p.add_target("nope", {10, 10, 20, 20}), "unknown stream 'nope'");
  refused(p.add_target("cam", {NAN, 10, 20, 20}), "non-finite");
  refused(p.add_target("cam", {650, 10, 80, 20}), "not inside the 640x480 frame");
  refused(p.add_target("cam", {10, 10, 0, 20}), "w > 0 and h > 0");

  auto added = p.add_target("cam", {300, 200, 40, 40}, "added");
  ASSERT_EQ(added.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  const AddTargetResult a = added.get();
  ASSERT_TRUE(a.ok) << a.error;
  EXPECT_EQ(a.id, 2) << "ids continue from the config's target";
  refused(p.add_target("cam", {100, 100, 30, 30}), "already has 2 targets (the limit)");

  // Listed as soon as it is answered (read your writes).
  std::vector<TrackRecord> listed;
  ASSERT_TRUE(p.list_targets("cam", listed));
  ASSERT_EQ(listed.size(), 2u);
  EXPECT_EQ(listed[1].label, "added");

  auto removed = p.remove_target("cam", a.id);
  ASSERT_EQ(removed.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  EXPECT_TRUE(removed.get().ok);
  refused(p.remove_target("cam", a.id), "has no target 2");
  // An id is never reused: the next target gets 3.
  auto again = p.add_target("cam", {300, 200, 40, 40});
  ASSERT_EQ(again.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  EXPECT_EQ(again.get().id, 3);
  p.stop();
  const auto frames = sink->frames("cam");
  ASSERT_FALSE(frames.empty());
  bool saw_removed = false;
  for (const auto& f : frames)
    for (const EndedTrack& e : f.ended)
      saw_removed = saw_removed || (e.id == 2 && e.reason == "removed");
  EXPECT_TRUE(saw_removed) << "the removal is published with the frame it took effect on";
  EXPECT_EQ(p.status()[0].state, StreamState::Ended) << "stop() publishes the final state";
}

TEST(LivePipeline, BrokenStreamFailsAloneWhileTheOthersGoOn) {
  StreamParams missing;
  missing.id = "missing";
  missing.source.uri = "/nonexistent/clip.mp4";
  const StreamParams good = synthetic_stream("good", 30, 2, 4);
  LivePipelineParams lp;
  lp.workers = 2;
  PipelineRun r = run_to_end(lp, {missing, good}, detector_for_tests(false));
  const auto st = r.pipeline->status();
  EXPECT_EQ(st[0].state, StreamState::Failed);
  EXPECT_NE(st[0].last_error.find("/nonexistent/clip.mp4"), std::string::npos) << st[0].last_error;
  EXPECT_EQ(st[1].state, StreamState::Ended);
  EXPECT_EQ(r.sink->frames("good").size(), 30u);
}

// A folder of six frames of the synthetic scene, through the pipeline; the
// frames in `odd` are written by `write_odd` (file stem, index) instead.
StreamStatus run_folder(const std::string& name, std::initializer_list<int> odd,
                        const std::function<void(const fs::path&, int)>& write_odd) {
  const fs::path dir = motiontrack::test::scratch_dir() / ("motiontrack_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  SyntheticSceneParams sp;
  sp.frames = 6;
  const SyntheticScene scene(sp);
  for (int i = 0; i < 6; ++i) {
    char file[32];
    std::snprintf(file, sizeof file, "%08d", i + 1);
    if (std::find(odd.begin(), odd.end(), i) != odd.end())
      write_odd(dir / file, i);
    else
      cv::imwrite((dir / file).string() + ".jpg", scene.frame(i));
  }
  StreamParams s;
  s.id = "folder";
  s.source.uri = dir.string();
  s.targets.push_back({scene.truth(0)[0], ""});
  LivePipelineParams lp;
  lp.workers = 1;
  PipelineRun r = run_to_end(lp, {s}, detector_for_tests(false));
  const StreamStatus st = r.pipeline->status()[0];
  fs::remove_all(dir);
  return st;
}

// A folder of six frames with the given ones corrupt, through the pipeline.
StreamStatus run_folder_with_corrupt(const std::string& name, std::initializer_list<int> corrupt) {
  return run_folder(name, corrupt, [](const fs::path& stem, int) {
    std::ofstream(stem.string() + ".jpg") << "this is not a JPEG";
  });
}

TEST(ImageHeader, SizesOfEveryFormatAFolderReadsAndNothingFromGarbage) {
  const fs::path seeds = fs::path(MOTIONTRACK_SOURCE_DIR) / "tests/fuzz/corpus/fuzz_image_header";
  for (const char* f : {"tiny.png", "tiny.jpg", "tiny.bmp", "tiny.ppm"}) {
    const auto s = live::image_file_header_size((seeds / f).string());
    ASSERT_TRUE(s) << f;
    EXPECT_EQ(*s, cv::Size(8, 6)) << f;
  }
  EXPECT_EQ(live::image_file_header_size((seeds / "comment.pgm").string()), cv::Size(12, 7));
  EXPECT_EQ(live::image_file_header_size((seeds / "huge-header.png").string()),
            cv::Size(30000, 30000));
  const uint8_t cut[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n', 0, 0, 0, 13, 'I', 'H'};
  EXPECT_FALSE(live::image_header_size(cut, sizeof cut));
  const uint8_t text[] = "this is not an image";
  EXPECT_FALSE(live::image_header_size(text, sizeof text));
  EXPECT_FALSE(live::image_file_header_size("/no/such/file.png"));
}

// A PNG whose header claims 30000 x 30000 is refused by
// its header, before the decoder allocates 2.7 GB, and skipped.
TEST(LivePipeline, AnImageWhoseHeaderClaimsAHugeSizeIsSkippedUndecoded) {
  const fs::path seed = fs::path(MOTIONTRACK_SOURCE_DIR) / "tests/fuzz/corpus/fuzz_image_header";
  const StreamStatus st = run_folder("folder_huge", {3}, [&](const fs::path& stem, int) {
    fs::copy_file(seed / "huge-header.png", stem.string() + ".png");
  });
  EXPECT_EQ(st.state, StreamState::Ended) << st.last_error;
  EXPECT_EQ(st.skipped, 1u);
  EXPECT_EQ(st.processed, 5u);
  EXPECT_NE(st.last_error.find("declares 30000x30000"), std::string::npos) << st.last_error;
}

// Images of another size than the first are skipped with
// that reason, not tracked with the old geometry in silence.
TEST(LivePipeline, FolderImagesOfAnotherSizeAreSkippedWithTheReason) {
  const StreamStatus st = run_folder("folder_resized", {3, 4}, [](const fs::path& stem, int) {
    cv::imwrite(stem.string() + ".jpg", cv::Mat(240, 320, CV_8UC3, cv::Scalar(50, 90, 130)));
  });
  EXPECT_EQ(st.state, StreamState::Ended) << st.last_error;
  EXPECT_EQ(st.skipped, 2u);
  EXPECT_EQ(st.processed, 4u);
  EXPECT_NE(st.last_error.find("is 320x240, not the stream's 640x480"), std::string::npos)
      << st.last_error;
}

// One stream with no targets from `uri`, through the pipeline to its end.
static StreamStatus run_source(const std::string& id, const std::string& uri) {
  StreamParams s;
  s.id = id;
  s.source.uri = uri;
  LivePipelineParams lp;
  lp.workers = 1;
  PipelineRun r = run_to_end(lp, {s}, detector_for_tests(false));
  return r.pipeline->status()[0];
}

// A video whose frames change size part-way (a camera's stream cut into a
// file, as raw MJPEG: JPEGs one after another) fails with the reason once
// the size changes; it is neither ended in silence nor read again.
TEST(LivePipeline, AVideoFileWhoseFrameSizeChangesFailsWithTheReason) {
  const std::string file = test::scratch("resized.mjpeg");
  {
    SyntheticSceneParams sp;
    const SyntheticScene scene(sp);
    std::ofstream out(file, std::ios::binary);
    std::vector<uchar> jpeg;
    for (int i = 0; i < 20; ++i) {
      cv::Mat f = scene.frame(i);
      if (i >= 10)
        cv::resize(f, f, {f.cols / 2, f.rows / 2});
      cv::imencode(".jpg", f, jpeg);
      out.write(reinterpret_cast<const char*>(jpeg.data()), std::streamsize(jpeg.size()));
    }
  }
  const StreamStatus st = run_source("resized", file);
  EXPECT_EQ(st.state, StreamState::Failed) << st.last_error;
  EXPECT_EQ(st.processed, 10u);
  EXPECT_NE(st.last_error.find("the frame size changed from 640x480 to 320x240"), std::string::npos)
      << st.last_error;
}

// A uri that is a link to itself is refused with the system's reason,
// not as a file that is not there.
TEST(LivePipeline, ASymlinkLoopIsNamedAsOne) {
  const std::string loop = test::scratch("loop.mp4");
  fs::remove(loop);
  fs::create_symlink(loop, loop);
  const StreamStatus st = run_source("loop", loop);
  fs::remove(loop);
  EXPECT_EQ(st.state, StreamState::Failed);
  EXPECT_NE(st.last_error.find("symbolic links"), std::string::npos) << st.last_error;
}

TEST(LivePipeline, CorruptImageInAFolderIsSkipped) {
  const StreamStatus st = run_folder_with_corrupt("folder", {2});
  EXPECT_EQ(st.kind, SourceKind::Folder);
  EXPECT_EQ(st.skipped, 1u);
  EXPECT_EQ(st.processed, 5u);
  EXPECT_NE(st.last_error.find("00000003.jpg"), std::string::npos) << st.last_error;
  EXPECT_EQ(st.state, StreamState::Ended);
}

// An initial target that the config could not check (a folder's frame size
// is known only once read) and that lies outside the first frame is refused
// alone: the stream runs with the others and says why.
// A folder of the synthetic scene's ten frames (one target, whose first box
// is `truth`), run to its end with the initial targets `targets(truth)`.
PipelineRun run_folder_with_targets(const std::function<std::vector<InitialTarget>(Box)>& targets) {
  StreamParams s;
  s.id = "folder";
  s.source.uri = test::synthetic_footage(1, 10);
  SyntheticSceneParams sp; // the footage's own scene
  sp.targets = 1;
  sp.frames = 10;
  s.targets = targets(SyntheticScene(sp).truth(0)[0]);
  LivePipelineParams lp;
  lp.workers = 1;
  return run_to_end(lp, {s}, detector_for_tests(false));
}

TEST(LivePipeline, InitialTargetOutsideTheFirstFrameIsRefusedAlone) {
  PipelineRun r = run_folder_with_targets([](Box inside) {
    return std::vector<InitialTarget>{{inside, "ok"}, {Box{8906, 8957, 40, 40}, "far"}};
  });
  const StreamStatus st = r.pipeline->status()[0];
  EXPECT_EQ(st.state, StreamState::Ended);
  EXPECT_EQ(st.processed, 10u);
  EXPECT_EQ(st.targets, 1);
  EXPECT_NE(st.last_error.find("initial target 2 ('far') refused: box 8906"), std::string::npos)
      << st.last_error;
  EXPECT_NE(st.last_error.find("not inside the 640x480 frame"), std::string::npos);
  for (const auto& f : r.sink->frames("folder")) {
    ASSERT_EQ(f.tracks.size(), 1u);
    EXPECT_EQ(f.tracks[0].label, "ok");
  }
}

TEST(LivePipeline, EveryRefusedInitialTargetIsNamedAndABoxPastTheEdgeIsClipped) {
  PipelineRun r = run_folder_with_targets([](Box edge) {
    edge.w = 640.4 - edge.x; // past the right edge by 0.4 px, as a real ground truth can be
    return std::vector<InitialTarget>{
        {Box{8906, 8957, 40, 40}, "far"}, {edge, "edge"}, {Box{-100, 10, 50, 50}, "left"}};
  });
  const StreamStatus st = r.pipeline->status()[0];
  EXPECT_EQ(st.targets, 1);
  EXPECT_NE(st.last_error.find("initial target 1 ('far') refused"), std::string::npos)
      << st.last_error;
  EXPECT_NE(st.last_error.find("initial target 3 ('left') refused"), std::string::npos)
      << st.last_error;
  const auto frames = r.sink->frames("folder");
  ASSERT_FALSE(frames.empty());
  ASSERT_EQ(frames[0].tracks.size(), 1u);
  EXPECT_EQ(frames[0].tracks[0].label, "edge");
  EXPECT_LE(frames[0].tracks[0].result.box.x + frames[0].tracks[0].result.box.w, 640.0)
      << "the first box is the clipped one";
}

// Cameras at runtime: one added to a running pipeline
// is tracked, refused by the config's rules when it breaks them, and one
// removed drains, is retired and frees its id, while the other stream
// goes on throughout.
TEST(LivePipeline, StreamsAreAddedAndRemovedAtRuntimeWhileTheOthersGoOn) {
  LivePipelineParams lp;
  lp.workers = 2;
  lp.max_streams = 2;
  StreamParams a = synthetic_stream("a", 250, 1, 3, /*realtime=*/true);
  a.source.loop = true;
  LivePipeline p(lp, TrackerParams::variant("full"), detector_for_tests(false), {a});
  auto sink = std::make_shared<CollectingSink>();
  p.add_sink(sink);
  p.start();
  const auto processed = [&](const std::string& id) -> uint64_t {
    for (const auto& st : p.status())
      if (st.id == id)
        return st.processed;
    return 0;
  };
  const auto wait_processed = [&](const std::string& id, uint64_t n) {
    for (int i = 0; i < 1500 && processed(id) < n; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return processed(id) >= n;
  };
  ASSERT_TRUE(wait_processed("a", 5));

  StreamParams b = synthetic_stream("b", 250, 1, 5, /*realtime=*/true);
  b.source.loop = true;
  EXPECT_EQ(p.add_stream(b), "");
  EXPECT_EQ(p.add_stream(b), "stream id 'b' is used twice");
  EXPECT_EQ(p.add_stream(synthetic_stream("c", 10, 0, 1)), "3 streams, limit 2");
  ASSERT_TRUE(wait_processed("b", 10)) << "the added stream is tracked";
  EXPECT_EQ(p.stream_ids(), (std::vector<std::string>{"a", "b"}));

  auto removed = p.remove_stream("b");
  ASSERT_EQ(removed.wait_for(std::chrono::seconds(30)), std::future_status::ready);
  const AddTargetResult r = removed.get();
  EXPECT_TRUE(r.ok) << r.error;
  EXPECT_EQ(p.stream_ids(), (std::vector<std::string>{"a"}));
  EXPECT_EQ(sink->removed(), (std::vector<std::string>{"b"}));
  // Its last frames went out before it was retired, and nothing after.
  const size_t b_frames = sink->frames("b").size();
  EXPECT_GE(b_frames, 10u);
  EXPECT_EQ(p.remove_stream("b").get().error, "unknown stream 'b'");

  // The other stream went on, and goes on.
  const uint64_t a_before = processed("a");
  ASSERT_TRUE(wait_processed("a", a_before + 10));
  EXPECT_EQ(sink->frames("b").size(), b_frames);

  // The id is free again: the same camera comes back under it.
  EXPECT_EQ(p.add_stream(b), "");
  ASSERT_TRUE(wait_processed("b", 5));
  p.stop();
  EXPECT_EQ(p.add_stream(synthetic_stream("d", 10, 0, 1)), "the server is stopping");
}

// Churn: a camera added and removed over and over, without waiting for
// its frames, while another stream runs. Every removal is answered, the
// list and the target count come back to where they were, and (under
// ThreadSanitizer, scripts/test.sh) no stage touches a retired stream.
TEST(LivePipeline, ACameraAddedAndRemovedOverAndOverLeavesNothingBehind) {
  LivePipelineParams lp;
  lp.workers = 2;
  lp.max_targets = 3; // a's 1 and b's 2: room for b only when its last copy gave its back
  StreamParams a = synthetic_stream("a", 250, 1, 3, /*realtime=*/true);
  a.source.loop = true;
  LivePipeline p(lp, TrackerParams::variant("full"), detector_for_tests(false), {a});
  auto sink = std::make_shared<CollectingSink>();
  p.add_sink(sink);
  p.start();
  StreamParams b = synthetic_stream("b", 250, 2, 5, /*realtime=*/true);
  b.source.loop = true;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(p.add_stream(b), "") << "round " << i;
    if (i % 2)
      std::this_thread::sleep_for(std::chrono::milliseconds(30)); // some rounds see frames
    auto removed = p.remove_stream("b");
    ASSERT_EQ(removed.wait_for(std::chrono::seconds(30)), std::future_status::ready) << i;
    ASSERT_TRUE(removed.get().ok) << i;
  }
  EXPECT_EQ(p.stream_ids(), std::vector<std::string>{"a"});
  EXPECT_EQ(sink->removed().size(), 20u);
  // The targets of every removed copy were given back.
  EXPECT_EQ(p.add_stream(b), "");
  p.stop();
}

// A sink that takes its time (a slow disk, a congested network): the
// publish stage falls behind the update stage by many frames.
class SlowSink final : public TrackSink {
public:
  void on_frame(const FrameTracks&) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
};

// A caller reads its own writes: once an add or a remove is answered, the
// list shows it, however far behind the sinks are. (It answered from the
// last *published* frame once, so a client that added and listed at once
// could miss its own target; the DDS test met it under ASan.)
TEST(LivePipeline, TargetListShowsAnAnsweredAddOrRemoveAtOnceWhateverTheSinksLag) {
  LivePipelineParams lp;
  lp.workers = 1;
  StreamParams sp = synthetic_stream("cam", 400, 0, 9);
  LivePipeline p(lp, TrackerParams::variant("full"), detector_for_tests(false), {sp});
  p.add_sink(std::make_shared<SlowSink>());
  p.start();
  for (int i = 0; i < 1500 && p.status()[0].size.width == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  for (int i = 0; i < 5; ++i) {
    auto added = p.add_target("cam", {300.0 + i, 200, 40, 40});
    ASSERT_EQ(added.wait_for(std::chrono::seconds(30)), std::future_status::ready);
    const AddTargetResult a = added.get();
    ASSERT_TRUE(a.ok) << a.error;
    std::vector<TrackRecord> listed;
    ASSERT_TRUE(p.list_targets("cam", listed));
    ASSERT_EQ(listed.size(), 1u) << "after add " << i;
    EXPECT_EQ(listed[0].id, a.id);
    auto removed = p.remove_target("cam", a.id);
    ASSERT_EQ(removed.wait_for(std::chrono::seconds(30)), std::future_status::ready);
    ASSERT_TRUE(removed.get().ok);
    ASSERT_TRUE(p.list_targets("cam", listed));
    EXPECT_TRUE(listed.empty()) << "after remove " << i;
  }
  p.stop();
}

// A sink that fails on everything, as a full disk or a dead network would.
class BrokenSink final : public TrackSink {
public:
  std::string name() const override { return "broken"; }
  void on_frame(const FrameTracks&) override { throw std::runtime_error("disk full"); }
  void on_status(const StreamStatus&) override { throw std::runtime_error("disk full"); }
};

// A detector (NCC inside) whose every third detection throws, as a bad
// crop or a backend error would; templates are made normally.
class FlakyDetector final : public Detector {
public:
  explicit FlakyDetector(std::unique_ptr<Detector> inner) : inner_(std::move(inner)) {}
  std::string name() const override { return "flaky"; }
  double standard_crop_side(cv::Size2d t) const override { return inner_->standard_crop_side(t); }
  std::unique_ptr<TargetTemplate> make_template(const DetectorFrame& f, const Box& b) override {
    return inner_->make_template(f, b);
  }
  Detection detect(const DetectorFrame& f, const TargetTemplate& t,
                   const SearchRequest& q) override {
    if (++calls_ % 3 == 0)
      throw std::runtime_error("bad crop");
    return inner_->detect(f, t, q);
  }

private:
  std::unique_ptr<Detector> inner_;
  int calls_ = 0;
};

TEST(LivePipeline, FaultsOfASinkAndOfTheDetectorAreContainedCountedAndReportedOnce) {
  LivePipelineParams lp;
  lp.workers = 2;
  lp.detector_factory = [](const DetectorParams& p) -> std::unique_ptr<Detector> {
    return std::make_unique<FlakyDetector>(Detector::create(p));
  };
  const StreamParams sp = synthetic_stream("s", 30, 2, 5);
  auto pipeline = std::make_unique<LivePipeline>(
      lp, TrackerParams::variant("full"), detector_for_tests(false), std::vector<StreamParams>{sp});
  std::mutex mu;
  std::map<std::string, int> reports;
  pipeline->set_fault_reporter([&](const std::string& where, const std::string& what, uint64_t) {
    std::lock_guard lock(mu);
    ++reports[where + ": " + what];
  });
  auto collected = std::make_shared<CollectingSink>();
  pipeline->add_sink(std::make_shared<BrokenSink>()); // first: it must not starve the next
  pipeline->add_sink(collected);
  const auto began = std::chrono::steady_clock::now();
  pipeline->start();
  ASSERT_TRUE(pipeline->wait_until_done(60));
  pipeline->stop();
  const double ran_ns = double(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - began)
          .count());

  const auto frames = collected->frames("s");
  ASSERT_EQ(frames.size(), 30u) << "every frame reaches the sink after the broken one";
  for (const auto& f : frames)
    EXPECT_EQ(f.tracks.size(), 2u) << "a failed detection coasts; the target stays";
  EXPECT_EQ(pipeline->status()[0].state, StreamState::Ended);
  const auto faults = pipeline->faults();
  EXPECT_GE(faults.at("sink broken"), 30u); // every frame, and the status changes
  EXPECT_GE(faults.at("detector"), 10u);    // a third of ~60 detections, over 2 workers
  // Reported the first time, then at most once a rate-limit window, not
  // once per fault (a slow machine's run spans more windows).
  const int most = 1 + int(ran_ns / double(FaultLog::kReportInterval_ns));
  std::lock_guard lock(mu);
  for (const char* where : {"sink broken: disk full", "detector: bad crop"}) {
    EXPECT_GE(reports[where], 1) << where;
    EXPECT_LE(reports[where], most) << where << " in " << ran_ns / 1e9 << " s";
  }
}

// A detector (NCC inside) that fails on every frame of one size, as a
// backend would on one camera's odd format.
class FailsOnWidthDetector final : public Detector {
public:
  FailsOnWidthDetector(std::unique_ptr<Detector> inner, int width)
      : inner_(std::move(inner)), width_(width) {}
  std::string name() const override { return "fails-on-width"; }
  double standard_crop_side(cv::Size2d t) const override { return inner_->standard_crop_side(t); }
  std::unique_ptr<TargetTemplate> make_template(const DetectorFrame& f, const Box& b) override {
    return inner_->make_template(f, b);
  }
  Detection detect(const DetectorFrame& f, const TargetTemplate& t,
                   const SearchRequest& q) override {
    if (f.bgr.cols == width_)
      throw std::runtime_error("unsupported frame");
    return inner_->detect(f, t, q);
  }

private:
  std::unique_ptr<Detector> inner_;
  int width_;
};

// Faults that never stop fail their stream alone: it is marked failed with
// the reason and stopped after fail_after_faulty_frames frames, and the
// other stream is tracked to its end, every frame.
TEST(LivePipeline, AStreamWhoseDetectionsAlwaysFailIsFailedAloneAndTheOthersGoOn) {
  LivePipelineParams lp;
  lp.workers = 2;
  lp.fail_after_faulty_frames = 12;
  lp.detector_factory = [](const DetectorParams& p) -> std::unique_ptr<Detector> {
    return std::make_unique<FailsOnWidthDetector>(Detector::create(p), 352);
  };
  StreamParams bad = synthetic_stream("bad", 400, 2, 3);
  bad.source.synthetic.width = 352; // not the warm-up frame's 320 x 240
  bad.source.synthetic.height = 288;
  bad.targets.clear();
  bad.targets.push_back({Box{100, 80, 40, 40}, "t"});
  const StreamParams good = synthetic_stream("good", 60, 2, 5);
  std::mutex mu;
  std::vector<std::string> reports;
  auto pipeline =
      std::make_unique<LivePipeline>(lp, TrackerParams::variant("full"), detector_for_tests(false),
                                     std::vector<StreamParams>{bad, good});
  pipeline->set_fault_reporter([&](const std::string& where, const std::string& what, uint64_t) {
    std::lock_guard lock(mu);
    reports.push_back(where + ": " + what);
  });
  auto collected = std::make_shared<CollectingSink>();
  pipeline->add_sink(collected);
  pipeline->start();
  ASSERT_TRUE(pipeline->wait_until_done(60)) << "a failed stream must drain and end";
  pipeline->stop();

  const auto status = pipeline->status();
  EXPECT_EQ(status[0].state, StreamState::Failed);
  EXPECT_NE(status[0].last_error.find("every detection failed on 12 frames in a row"),
            std::string::npos)
      << status[0].last_error;
  // Stopped soon after the limit: the frames read ahead still drain.
  EXPECT_GE(status[0].processed, 12u);
  EXPECT_LT(status[0].processed, 12u + 8 + 3 * 2 + 4) << "the capture was not stopped";
  EXPECT_EQ(status[1].state, StreamState::Ended);
  EXPECT_EQ(status[1].processed, 60u);
  EXPECT_EQ(collected->frames("good").size(), 60u);
  EXPECT_EQ(pipeline->faults().at("stream failed"), 1u);
  std::lock_guard lock(mu);
  bool named = false;
  for (const auto& r : reports)
    named = named || r.find("stream 'bad': every detection failed") != std::string::npos;
  EXPECT_TRUE(named) << "the failure is reported with the stream's name";
}

// The frame size comes from the first image that decodes: corrupt first
// images are skipped like any other, not a failure of the stream.
TEST(LivePipeline, CorruptFirstImagesOfAFolderAreSkippedToo) {
  const StreamStatus st = run_folder_with_corrupt("folder_first", {0, 1});
  EXPECT_EQ(st.state, StreamState::Ended) << st.last_error;
  EXPECT_EQ(st.skipped, 2u);
  EXPECT_EQ(st.processed, 4u);
  EXPECT_EQ(st.size.width, 640);
}

// A pipeline that hung at a stream's end, its cause tested without the race: when the final
// state is reported (the call that wakes the flow stage), the capture must
// already read as finished, or a flow stage woken by it can go back to
// sleep for ever. Deterministic, unlike the repeat below.
TEST(StreamCapture, IsFinishedWhenItReportsItsFinalState) {
  const fs::path dir = motiontrack::test::scratch_dir() / "motiontrack_test_capture_end";
  fs::remove_all(dir);
  fs::create_directories(dir);
  cv::imwrite((dir / "00000001.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(9, 9, 9)));
  StreamParams s;
  s.id = "end";
  s.source.uri = dir.string();
  std::atomic<int> frames{0};
  std::atomic<bool> reported{false}, finished_when_reported{false};
  std::unique_ptr<StreamCapture> capture;
  capture = std::make_unique<StreamCapture>(
      s, [&](CapturedFrame&&) { ++frames; },
      [&](StreamState st, const std::string&) {
        if (st == StreamState::Ended || st == StreamState::Failed) {
          finished_when_reported = capture->finished();
          reported = true;
        }
      },
      [](const std::string&) {});
  capture->start();
  ASSERT_TRUE(test::wait_for([&] { return reported.load(); }, 10));
  capture->join();
  EXPECT_EQ(frames.load(), 1);
  EXPECT_TRUE(finished_when_reported) << "the final state came before finished()";
  fs::remove_all(dir);
}

// A stream that ends must let the pipeline drain every time: the capture
// thread marks itself finished before the state change wakes the flow
// stage (the other order lost that wake-up in 2 runs of 3 of the server).
TEST(LivePipeline, AnEndedStreamAlwaysDrains) {
  const fs::path dir = motiontrack::test::scratch_dir() / "motiontrack_test_drain";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const cv::Mat img(48, 64, CV_8UC3, cv::Scalar(40, 80, 120));
  for (int i = 0; i < 4; ++i)
    cv::imwrite((dir / ("0000000" + std::to_string(i + 1) + ".png")).string(), img);
  std::ofstream(dir / "00000005.png") << "not an image";
  StreamParams s;
  s.id = "drain";
  s.source.uri = dir.string();
  LivePipelineParams lp;
  lp.workers = 1;
  // 200 endings (under TSan too, in scripts/test.sh). The
  // race window is nanoseconds here: with the old order put back, 200 runs
  // still passed in Release, so the order itself is pinned down by
  // StreamCapture.IsFinishedWhenItReportsItsFinalState above.
  for (int run = 0; run < 200; ++run) {
    LivePipeline p(lp, TrackerParams::variant("full"), detector_for_tests(false), {s});
    p.start();
    ASSERT_TRUE(p.wait_until_done(10)) << "run " << run << ": the pipeline did not drain";
    p.stop();
    EXPECT_EQ(p.status()[0].processed, 4u);
  }
  fs::remove_all(dir);
}

TEST(LivePipeline, TruncatedVideoFileEndsTheStreamWithoutHarm) {
  const fs::path file = motiontrack::test::scratch_dir() / "motiontrack_test_truncated.avi";
  SyntheticSceneParams sp;
  sp.frames = 40;
  const SyntheticScene scene(sp);
  {
    cv::VideoWriter w(file.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                      25, {sp.width, sp.height});
    ASSERT_TRUE(w.isOpened()) << "no MJPG writer in this OpenCV build";
    for (int i = 0; i < 40; ++i)
      w.write(scene.frame(i));
  }
  fs::resize_file(file, fs::file_size(file) / 2); // cut mid-frame, index lost
  StreamParams s;
  s.id = "cut";
  s.source.uri = file.string();
  s.targets.push_back({scene.truth(0)[0], ""});
  LivePipelineParams lp;
  lp.workers = 1;
  PipelineRun r = run_to_end(lp, {s}, detector_for_tests(false));
  const StreamStatus st = r.pipeline->status()[0];
  EXPECT_EQ(st.state, StreamState::Ended);
  EXPECT_GT(st.processed, 5u);
  EXPECT_LT(st.processed, 40u);
  EXPECT_EQ(st.size, cv::Size(640, 480));
  fs::remove(file);
}

TEST(LivePipeline, RefusesTooManyStreamsOrTargetsAtStart) {
  LivePipelineParams lp;
  lp.max_streams = 1;
  EXPECT_THROW(LivePipeline(lp, TrackerParams{}, detector_for_tests(false),
                            {synthetic_stream("a", 5, 1, 1), synthetic_stream("b", 5, 1, 1)}),
               std::invalid_argument);
  LivePipelineParams lt;
  lt.max_targets = 2;
  EXPECT_THROW(LivePipeline(lt, TrackerParams{}, detector_for_tests(false),
                            {synthetic_stream("a", 5, 3, 1)}),
               std::invalid_argument);
}

// The capture reads frames into a pool's buffers (pipeline/common/buffer_pool.h):
// a buffer is used again only once nobody else holds it.
TEST(BufferPool, UsesABufferAgainOnlyOnceNobodyElseHoldsIt) {
  BufferPool pool(4);
  cv::Mat a = pool.acquire({64, 48}, CV_8UC3);
  const uchar* first = a.data;
  cv::Mat b = pool.acquire({64, 48}, CV_8UC3);
  EXPECT_NE(b.data, first) << "a buffer still held was handed out again";
  cv::Mat roi = a(cv::Rect(0, 0, 8, 8)); // a view holds the buffer too
  a.release();
  cv::Mat c = pool.acquire({64, 48}, CV_8UC3);
  EXPECT_NE(c.data, first) << "a buffer held through a view was handed out again";
  roi.release();
  cv::Mat d = pool.acquire({64, 48}, CV_8UC3);
  EXPECT_EQ(d.data, first) << "a free buffer was not used again";
  EXPECT_EQ(pool.pooled(), 3u);
  // Continuous, with room for a vector writer past its end (FFmpeg's swscale).
  EXPECT_TRUE(d.isContinuous());
  EXPECT_GE(size_t(d.datalimit - (d.data + d.total() * d.elemSize())), BufferPool::kSlack);
}

TEST(BufferPool, BeyondItsCapacityFramesAreNewAndASizeChangeReplacesFreeBuffers) {
  BufferPool pool(2);
  std::vector<cv::Mat> held;
  for (int i = 0; i < 3; ++i)
    held.push_back(pool.acquire({64, 48}, CV_8UC3));
  EXPECT_EQ(pool.pooled(), 2u);
  EXPECT_NE(held[2].data, held[0].data);
  EXPECT_NE(held[2].data, held[1].data);
  held.clear();
  // The source reopened at a smaller size: the full pool's free buffers of
  // the old size give their places to the new size, one by one.
  cv::Mat small = pool.acquire({32, 24}, CV_8UC3);
  EXPECT_EQ(small.size(), cv::Size(32, 24));
  EXPECT_EQ(small.type(), CV_8UC3);
  cv::Mat second = pool.acquire({32, 24}, CV_8UC3);
  const uchar* kept[] = {small.data, second.data};
  small.release(), second.release();
  for (int round = 0; round < 3; ++round) {
    cv::Mat a = pool.acquire({32, 24}, CV_8UC3);
    cv::Mat b = pool.acquire({32, 24}, CV_8UC3);
    EXPECT_TRUE((a.data == kept[0] && b.data == kept[1]) ||
                (a.data == kept[1] && b.data == kept[0]))
        << "round " << round << ": the new size's buffers were not used again";
  }
  EXPECT_EQ(pool.pooled(), 2u);
}

// A detection worker crops at two sizes (the 127 px template, the 255 px
// search region): with room in the pool, each size keeps its buffer.
TEST(BufferPool, TwoSizesInTurnBothKeepTheirBuffers) {
  BufferPool pool(4);
  cv::Mat t = pool.acquire({127, 127}, CV_8UC3);
  cv::Mat s = pool.acquire({255, 255}, CV_8UC3);
  const uchar* template_buffer = t.data;
  const uchar* search_buffer = s.data;
  t.release(), s.release();
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(pool.acquire({127, 127}, CV_8UC3).data, template_buffer) << i;
    EXPECT_EQ(pool.acquire({255, 255}, CV_8UC3).data, search_buffer) << i;
  }
  EXPECT_EQ(pool.pooled(), 2u);
}

TEST(SyntheticScene, RenderingIntoABufferGivesTheFrameAndKeepsTheBuffer) {
  SyntheticSceneParams p;
  p.width = 160, p.height = 120, p.frames = 10;
  const SyntheticScene scene(p);
  cv::Mat out(120, 160, CV_8UC3, cv::Scalar(1, 2, 3));
  const uchar* buffer = out.data;
  for (int i : {0, 7}) {
    scene.render(i, out);
    EXPECT_EQ(out.data, buffer);
    EXPECT_EQ(cv::norm(out, scene.frame(i), cv::NORM_INF), 0) << "frame " << i;
  }
}

// End to end on the capture thread: frames held downstream (here a window of
// the last six, as queues and stages hold them) are never written again,
// and the capture does use its buffers again.
TEST(StreamCapture, FramesHeldDownstreamAreNeverOverwrittenAndBuffersAreReused) {
  StreamParams s;
  s.id = "pool";
  s.source.uri = "synthetic";
  s.source.synthetic.width = 160;
  s.source.synthetic.height = 120;
  s.source.synthetic.frames = 80;
  const SyntheticScene scene(s.source.synthetic);
  std::deque<CapturedFrame> window;
  std::set<const uchar*> buffers;
  std::atomic<int> frames{0}, changed{0};
  std::atomic<bool> done{false};
  StreamCapture capture(
      s,
      [&](CapturedFrame&& f) {
        buffers.insert(f.bgr.data);
        window.push_back(std::move(f));
        if (window.size() > 6) {
          const CapturedFrame& old = window.front();
          changed += cv::norm(old.bgr, scene.frame(int(old.number)), cv::NORM_INF) != 0;
          window.pop_front();
        }
        ++frames;
      },
      [&](StreamState st, const std::string&) {
        if (st == StreamState::Ended || st == StreamState::Failed)
          done = true;
      },
      [](const std::string&) {});
  capture.start();
  ASSERT_TRUE(test::wait_for([&] { return done.load(); }, 30));
  capture.join();
  EXPECT_EQ(frames.load(), 80);
  EXPECT_EQ(changed.load(), 0) << "a frame was written while it was still held";
  EXPECT_LE(buffers.size(), StreamCapture::kPooledFrames) << "buffers were not used again";
}

} // namespace motiontrack
