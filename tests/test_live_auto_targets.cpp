// Automatic targets in the live pipeline: streams with no given targets
// whose tracks the object detector starts, labels with their class, bounds
// by the budgets and zones, and ends with a reason. What is "found" is the
// synthetic scene's truth, through an object detector of the test's own
// (it recognises the scene's frames by their pixels), so that every
// assertion is about the pipeline's rules, not YOLOX's eyesight; the real
// detector is the server test's and the evaluator's.
#include <algorithm>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>

#include <gtest/gtest.h>

#include "pipeline/live/live_pipeline.h"
#include "pipeline/scene/synthetic_scene.h"

namespace motiontrack {
namespace {

const bool kOneOpenCvThread = (cv::setNumThreads(1), true);

class CollectingSink final : public TrackSink {
public:
  void on_frame(const FrameTracks& f) override {
    std::lock_guard lock(mu_);
    FrameTracks copy = f;
    copy.frame = cv::Mat();
    frames_.push_back(std::move(copy));
  }
  std::vector<FrameTracks> frames() {
    std::lock_guard lock(mu_);
    return frames_;
  }

private:
  std::mutex mu_;
  std::vector<FrameTracks> frames_;
};

// Which of the scene's objects the test's detector reports on frame f.
using Visible = std::function<bool(int object, int frame)>;

// Finds the synthetic scene's objects: it knows each frame by a digest of
// its pixels and answers with that frame's true boxes, as class "person"
// (0), those `visible` allows. A frame it does not know finds nothing.
class SceneObjects final : public ObjectDetector {
public:
  SceneObjects(const SyntheticSceneParams& sp, Visible visible)
      : ObjectDetector({}, {"person", "car"}), scene_(sp), visible_(std::move(visible)) {
    for (int f = 0; f < sp.frames; ++f)
      frame_of_[digest(scene_.frame(f))] = f;
  }
  std::vector<ObjectDetection> detect(const cv::Mat& bgr) override {
    const auto it = frame_of_.find(digest(bgr));
    if (it == frame_of_.end())
      return {};
    std::vector<ObjectDetection> out;
    const std::vector<Box> truth = scene_.truth(it->second);
    for (size_t i = 0; i < truth.size(); ++i)
      if (visible_(int(i), it->second))
        out.push_back({truth[i], 0, 0.9f});
    return out;
  }
  std::string backend() const override { return "scene"; }
  cv::Mat input() override { return {}; }
  const float* run() override { return nullptr; }

private:
  static uint64_t digest(const cv::Mat& bgr) {
    uint64_t h = 1469598103934665603ull; // FNV-1a over the rows
    for (int y = 0; y < bgr.rows; ++y) {
      const uint8_t* row = bgr.ptr<uint8_t>(y);
      for (size_t x = 0; x < size_t(bgr.cols) * bgr.elemSize(); ++x)
        h = (h ^ row[x]) * 1099511628211ull;
    }
    return h;
  }
  SyntheticScene scene_;
  Visible visible_;
  std::map<uint64_t, int> frame_of_;
};

SyntheticSceneParams scene_params(int frames) {
  SyntheticSceneParams sp;
  sp.frames = frames;
  sp.targets = 3;
  sp.seed = 11;
  return sp;
}

StreamParams auto_stream(const std::string& id, const SyntheticSceneParams& sp) {
  StreamParams s;
  s.id = id;
  s.source.uri = "synthetic";
  s.source.realtime = false;
  s.source.synthetic = sp;
  s.auto_targets.enabled = true;
  s.auto_targets.every_frames = 5;
  return s;
}

LivePipelineParams pipeline_params(const SyntheticSceneParams& sp, Visible visible) {
  LivePipelineParams lp;
  lp.workers = 2;
  lp.object_detector_factory = [sp, visible](const ObjectDetectorParams&) {
    return std::make_unique<SceneObjects>(sp, visible);
  };
  return lp;
}

DetectorParams ncc() {
  DetectorParams d;
  d.kind = DetectorKind::Ncc;
  return d;
}

std::vector<FrameTracks> run_to_end(const LivePipelineParams& lp,
                                    const std::vector<StreamParams>& streams) {
  LivePipeline p(lp, TrackerParams::variant("full"), ncc(), streams);
  auto sink = std::make_shared<CollectingSink>();
  p.add_sink(sink);
  p.start();
  EXPECT_TRUE(p.wait_until_done(120)) << "the pipeline did not drain";
  p.stop();
  return sink->frames();
}

std::set<int> ids_seen(const std::vector<FrameTracks>& frames) {
  std::set<int> ids;
  for (const auto& f : frames)
    for (const auto& t : f.tracks)
      ids.insert(t.id);
  return ids;
}

const Visible kAll = [](int, int) { return true; };

} // namespace

// Nobody gives a target: each of the scene's objects gets one track on the
// first frame, labelled with its class, and keeps it.
TEST(LiveAutoTargets, EachObjectGetsOneTrackLabelledWithItsClass) {
  const SyntheticSceneParams sp = scene_params(40);
  const auto frames = run_to_end(pipeline_params(sp, kAll), {auto_stream("cam", sp)});
  ASSERT_EQ(frames.size(), 40u);
  ASSERT_EQ(frames[0].tracks.size(), 3u) << "every object starts on the first frame";
  for (const auto& t : frames[0].tracks) {
    EXPECT_EQ(t.label, "person");
    EXPECT_EQ(t.object_class, "person");
    EXPECT_FLOAT_EQ(t.class_score, 0.9f) << "the score of the detection that started it";
  }
  for (const auto& t : frames.back().tracks)
    EXPECT_EQ(t.object_class, "person") << "every frame's record of the track carries it";
  EXPECT_EQ(ids_seen(frames).size(), 3u) << "no object got a second track";
  for (const auto& f : frames)
    for (const auto& e : f.ended)
      ADD_FAILURE() << "track " << e.id << " ended '" << e.reason << "' on frame " << f.index;
}

// An object the detector stops seeing (while it sees the others) ends
// "not seen" after not_seen_s, published with the frame it ended on; the
// other tracks go on.
TEST(LiveAutoTargets, AnObjectNoLongerSeenEndsNotSeen) {
  const SyntheticSceneParams sp = scene_params(60);
  const Visible first_hides = [](int object, int frame) { return object != 0 || frame < 10; };
  StreamParams s = auto_stream("cam", sp);
  s.auto_targets.rules.not_seen_s = 0.4; // 10 frames at the scene's 25 fps: two rounds
  const auto frames = run_to_end(pipeline_params(sp, first_hides), {s});
  ASSERT_EQ(frames.size(), 60u);
  std::vector<std::pair<int64_t, EndedTrack>> ended;
  for (const auto& f : frames)
    for (const auto& e : f.ended)
      ended.push_back({f.index, e});
  ASSERT_EQ(ended.size(), 1u) << "only the hidden object's track ends";
  EXPECT_EQ(ended[0].second.reason, "not seen");
  EXPECT_EQ(ended[0].first, 15) << "last confirmed on frame 5: 0.4 s later is frame 15";
  EXPECT_EQ(frames.back().tracks.size(), 2u);
}

// The budgets hold: the stream's max_targets of automatic targets, and the
// pipeline's limit on a stream's targets.
TEST(LiveAutoTargets, NoMoreStartThanTheBudgetsAllow) {
  const SyntheticSceneParams sp = scene_params(20);
  StreamParams own = auto_stream("own", sp);
  own.auto_targets.rules.max_targets = 2;
  EXPECT_EQ(ids_seen(run_to_end(pipeline_params(sp, kAll), {own})).size(), 2u);
  LivePipelineParams lp = pipeline_params(sp, kAll);
  lp.max_targets_per_stream = 1;
  EXPECT_EQ(ids_seen(run_to_end(lp, {auto_stream("pipeline", sp)})).size(), 1u);
}

// Tracks start only where the zones allow: here, only objects whose feet
// stand in the lower half of the frame on the first frame.
TEST(LiveAutoTargets, TracksStartOnlyInsideTheZones) {
  SyntheticSceneParams sp = scene_params(10);
  StreamParams s = auto_stream("cam", sp);
  s.auto_targets.rules.start_zones = {{{0, 240}, {640, 240}, {640, 480}, {0, 480}}};
  int expected = 0;
  for (const Box& b : SyntheticScene(sp).truth(0))
    expected += zones_allow(s.auto_targets.rules, b) ? 1 : 0;
  ASSERT_GT(expected, 0) << "the scene has no object below: pick another seed";
  ASSERT_LT(expected, 3) << "the scene has every object below: pick another seed";
  const auto frames = run_to_end(pipeline_params(sp, kAll), {s});
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(int(frames[0].tracks.size()), expected);
}

// A class the detector does not know, or a detector that cannot be made,
// refuses the stream by name, at start and at runtime alike.
TEST(LiveAutoTargets, AnUnknownClassOrAMissingDetectorRefusesTheStream) {
  const SyntheticSceneParams sp = scene_params(10);
  StreamParams unicorns = auto_stream("cam", sp);
  unicorns.auto_targets.classes = {"unicorn"};
  try {
    LivePipeline p(pipeline_params(sp, kAll), TrackerParams::variant("full"), ncc(), {unicorns});
    ADD_FAILURE() << "a stream asking for an unknown class was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stream 'cam': auto_targets: classes: 'unicorn'"),
              std::string::npos)
        << e.what();
  }
  LivePipelineParams broken = pipeline_params(sp, kAll);
  broken.object_detector_factory =
      [](const ObjectDetectorParams&) -> std::unique_ptr<ObjectDetector> {
    throw std::runtime_error("models/yolox-nano/yolox_nano.onnx: cannot be read");
  };
  LivePipeline p(broken, TrackerParams::variant("full"), ncc(), {});
  const std::string why = p.add_stream(auto_stream("later", sp));
  EXPECT_NE(why.find("the object detector cannot be loaded"), std::string::npos) << why;
  EXPECT_NE(why.find("yolox_nano.onnx"), std::string::npos) << why;
  EXPECT_TRUE(p.stream_ids().empty());
}

// A stream added at runtime with automatic targets gets them as a
// configured one does, beside a stream with given targets that the object
// detector leaves alone.
TEST(LiveAutoTargets, AStreamAddedAtRuntimeFindsItsTargetsAndAGivenStreamIsLeftAlone) {
  const SyntheticSceneParams sp = scene_params(30);
  StreamParams given;
  given.id = "given";
  given.source.uri = "synthetic";
  given.source.realtime = false;
  given.source.synthetic = sp;
  given.targets.push_back({SyntheticScene(sp).truth(0)[1], "mine"});
  LivePipeline p(pipeline_params(sp, kAll), TrackerParams::variant("full"), ncc(), {given});
  auto sink = std::make_shared<CollectingSink>();
  p.add_sink(sink);
  p.start();
  EXPECT_EQ(p.add_stream(auto_stream("added", sp)), "");
  EXPECT_TRUE(p.wait_until_done(120));
  p.stop();
  std::map<std::string, std::set<std::string>> labels;
  std::map<std::string, std::set<int>> ids;
  for (const auto& f : sink->frames())
    for (const auto& t : f.tracks) {
      labels[f.stream_id].insert(t.label);
      ids[f.stream_id].insert(t.id);
    }
  EXPECT_EQ(labels["given"], (std::set<std::string>{"mine"}));
  EXPECT_EQ(ids["given"].size(), 1u);
  EXPECT_EQ(labels["added"], (std::set<std::string>{"person"}));
  EXPECT_EQ(ids["added"].size(), 3u);
}

} // namespace motiontrack
