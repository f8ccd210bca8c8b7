// The YAML config: the shipped default loads, and bad files are refused
// with the file, line and key named.
#include <filesystem>
#include <tuple>

#include <gtest/gtest.h>

#include "net/limits.h"

#include "server/config.h"

namespace motiontrack {

namespace {

std::string refusal(const std::string& yaml) {
  try {
    parse_config(yaml, "bad.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(accepted)";
}

const char* kStream = "streams:\n  - id: cam\n    uri: synthetic\n";

} // namespace

TEST(Config, AUriWithControlCharactersIsRefusedLikeAnId) {
  // A newline and ESC would forge log lines and `client streams` rows.
  const std::string nl = refusal("streams:\n  - id: a\n    uri: \"/tmp/x.mp4\\n[error] forged\"\n");
  EXPECT_NE(nl.find("streams[0].uri: holds a control character"), std::string::npos) << nl;
  const std::string esc = refusal("streams:\n  - id: a\n    uri: \"/tmp/\\e[2Jx.mp4\"\n");
  EXPECT_NE(esc.find("streams[0].uri: holds a control character"), std::string::npos) << esc;
  const std::string longer =
      refusal("streams:\n  - id: a\n    uri: /" + std::string(5000, 'a') + "\n");
  EXPECT_NE(longer.find("more than the 4096 allowed"), std::string::npos) << longer;
}

TEST(Config, ShippedDefaultLoadsWithTheDocumentedValues) {
  const auto path = std::filesystem::path(MOTIONTRACK_SOURCE_DIR) / "configs" / "default.yaml";
  const ServerConfig c = load_config(path.string());
  ASSERT_EQ(c.streams.size(), 1u);
  EXPECT_EQ(c.streams[0].id, "synthetic");
  EXPECT_EQ(resolve_kind(c.streams[0].source), SourceKind::Synthetic);
  EXPECT_TRUE(c.streams[0].source.realtime);
  EXPECT_EQ(c.streams[0].targets.size(), 3u) << "track_targets adds the scene's 3 targets";
  EXPECT_EQ(c.metrics.address, "127.0.0.1");
  // The file repeats the structs' defaults: reading it changes nothing.
  const TrackerParams d = TrackerParams::variant("full");
  EXPECT_EQ(c.tracker.reference_interval, d.reference_interval);
  EXPECT_DOUBLE_EQ(c.tracker.theta_d, d.theta_d);
  EXPECT_DOUBLE_EQ(c.tracker.region.theta_v, d.region.theta_v);
  EXPECT_DOUBLE_EQ(c.tracker.kalman.q_accel, d.kalman.q_accel);
  EXPECT_DOUBLE_EQ(c.tracker.motion.ransac_threshold, d.motion.ransac_threshold);
  EXPECT_EQ(c.tracker.motion.features_on_demand, d.motion.features_on_demand);
  EXPECT_EQ(c.tracker.motion.exact_area, d.motion.exact_area);
  EXPECT_EQ(c.tracker.motion.lo_ransac, d.motion.lo_ransac);
  EXPECT_EQ(c.tracker.motion.orb_levels, d.motion.orb_levels);
  EXPECT_EQ(c.tracker.motion.flow_levels, d.motion.flow_levels);
  EXPECT_EQ(c.tracker.motion.corner_level, d.motion.corner_level);
  EXPECT_EQ(c.tracker.motion.refit_rounds, d.motion.refit_rounds);
  EXPECT_EQ(c.streams[0].mask_method, StreamParams{}.mask_method);
  EXPECT_EQ(c.pipeline.queue_capacity, LivePipelineParams{}.queue_capacity);
  EXPECT_EQ(c.dds.domain, DdsConfig{}.domain);
  EXPECT_EQ(c.dds.wait_for_readers_s, DdsConfig{}.wait_for_readers_s);
  EXPECT_EQ(c.dds.preview.enabled, PreviewConfig{}.enabled);
  EXPECT_EQ(c.dds.preview.max_width, PreviewConfig{}.max_width);
  EXPECT_EQ(c.dds.preview.max_height, PreviewConfig{}.max_height);
  EXPECT_EQ(c.dds.preview.quality, PreviewConfig{}.quality);
  EXPECT_DOUBLE_EQ(c.dds.preview.fps, PreviewConfig{}.fps);
  EXPECT_EQ(c.pipeline.object_detector.backend, ObjectDetectorParams{}.backend);
  EXPECT_FLOAT_EQ(c.pipeline.object_detector.min_score, ObjectDetectorParams{}.min_score);
  EXPECT_FLOAT_EQ(c.pipeline.object_detector.nms_iou, ObjectDetectorParams{}.nms_iou);
  EXPECT_FALSE(c.streams[0].auto_targets.enabled) << "the demo stream's targets are given";
}

// A stream entry with only id and uri gets what the shipped file shows for
// its stream, key by key.
TEST(Config, AStreamEntryTakesTheDefaultsTheShippedFileShows) {
  const auto path = std::filesystem::path(MOTIONTRACK_SOURCE_DIR) / "configs" / "default.yaml";
  const StreamParams shipped = load_config(path.string()).streams.at(0);
  const StreamParams bare =
      parse_config("streams:\n  - id: synthetic\n    uri: synthetic\n", "bare.yaml").streams.at(0);
  EXPECT_EQ(bare.source.kind, shipped.source.kind);
  EXPECT_EQ(bare.source.realtime, shipped.source.realtime);
  EXPECT_TRUE(bare.source.realtime) << "the synthetic camera is paced";
  EXPECT_EQ(bare.source.fps, shipped.source.fps);
  EXPECT_EQ(bare.source.loop, shipped.source.loop);
  EXPECT_EQ(bare.source.rtsp_transport, shipped.source.rtsp_transport);
  EXPECT_EQ(bare.source.open_timeout_s, shipped.source.open_timeout_s);
  EXPECT_EQ(bare.source.read_timeout_s, shipped.source.read_timeout_s);
  EXPECT_EQ(bare.masks, shipped.masks);
  EXPECT_EQ(bare.mask_method, shipped.mask_method);
  EXPECT_EQ(bare.reconnect.initial_s, shipped.reconnect.initial_s);
  EXPECT_EQ(bare.reconnect.max_s, shipped.reconnect.max_s);
  EXPECT_EQ(bare.reconnect.factor, shipped.reconnect.factor);
  EXPECT_EQ(bare.reconnect.jitter, shipped.reconnect.jitter);
  EXPECT_EQ(bare.reconnect.max_attempts, shipped.reconnect.max_attempts);
  const auto &a = bare.source.synthetic, &b = shipped.source.synthetic;
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.targets, b.targets);
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(a.frames, 250);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.shake_px, b.shake_px);
  EXPECT_EQ(a.pan_px, b.pan_px);
  EXPECT_EQ(a.target_speed, b.target_speed);
  ASSERT_EQ(bare.targets.size(), shipped.targets.size());
  EXPECT_EQ(bare.targets.size(), 3u) << "the scene's targets are tracked";
  // A file is not paced, and given targets replace the scene's own.
  const ServerConfig f = parse_config("streams:\n  - id: f\n    uri: /tmp/x.mp4\n  - id: s\n"
                                      "    uri: synthetic\n    targets:\n      - box: [1, 2, 30, "
                                      "40]\n",
                                      "f.yaml");
  EXPECT_FALSE(f.streams[0].source.realtime);
  EXPECT_EQ(f.streams[1].targets.size(), 1u);
}

TEST(Config, MinimalFileTakesDefaults) {
  const ServerConfig c = parse_config(kStream, "min.yaml");
  EXPECT_EQ(c.pipeline.workers, 0);
  EXPECT_TRUE(c.tracker.decouple && c.tracker.predict && c.tracker.adaptive_region);
  EXPECT_EQ(c.streams[0].source.rtsp_transport, "tcp");
}

TEST(Config, VariantAndOverrides) {
  const ServerConfig c = parse_config(
      std::string("tracker:\n  variant: baseline\n  predict: true\n  theta_d: 0.5\n") + kStream,
      "v.yaml");
  EXPECT_FALSE(c.tracker.decouple);
  EXPECT_TRUE(c.tracker.predict);
  EXPECT_DOUBLE_EQ(c.tracker.theta_d, 0.5);
}

TEST(Config, RelativePathsAreRelativeToTheConfigFile) {
  const ServerConfig c =
      parse_config("streams:\n  - id: a\n    uri: clips/x.mp4\n  - id: b\n    uri: rtsp://h/s\n",
                   "/etc/mt/server.yaml");
  EXPECT_EQ(c.streams[0].source.uri, "/etc/mt/clips/x.mp4");
  EXPECT_EQ(c.streams[1].source.uri, "rtsp://h/s");
}

TEST(Config, RefusesUnknownKeyWithLineAndPath) {
  const std::string e = refusal(std::string("tracker:\n  theta_dd: 0.3\n") + kStream);
  EXPECT_NE(e.find("bad.yaml:2:3: tracker.theta_dd: unknown key"), std::string::npos) << e;
}

TEST(Config, RefusesWrongType) {
  const std::string e = refusal(std::string("pipeline:\n  workers: many\n") + kStream);
  EXPECT_NE(e.find("bad.yaml:2:12: pipeline.workers: expected an integer, found 'many'"),
            std::string::npos)
      << e;
  const std::string b = refusal(std::string("server:\n  exit_when_done: perhaps\n") + kStream);
  EXPECT_NE(b.find("server.exit_when_done: expected true or false"), std::string::npos) << b;
}

TEST(Config, ReadsTheMaskMethodAndRefusesAnUnknownOne) {
  const ServerConfig c = parse_config(
      "streams:\n  - id: s\n    uri: synthetic\n    masks: true\n    mask_method: grabcut\n",
      "m.yaml");
  EXPECT_EQ(c.streams.at(0).mask_method, MaskMethod::GrabCut);
  const std::string e =
      refusal("streams:\n  - id: s\n    uri: synthetic\n    mask_method: magic\n");
  EXPECT_NE(e.find("bad.yaml:4:18: streams[0].mask_method"), std::string::npos) << e;
}

TEST(Config, ReadsAutomaticTargetsWithTheirZones) {
  const ServerConfig c =
      parse_config("object_detector:\n  min_score: 0.4\n"
                   "streams:\n"
                   "  - id: door\n"
                   "    uri: synthetic\n"
                   "    auto_targets:\n"
                   "      classes: [person, car]\n"
                   "      every_frames: 3\n"
                   "      min_score: 0.7\n"
                   "      not_seen_s: 2.5\n"
                   "      max_targets: 6\n"
                   "      min_size: 12\n"
                   "      reacquire_s: 1.5\n"
                   "      zones: [[[0, 200], [640, 200], [640, 480]]]\n"
                   "      exclude_zones: [[[0, 0], [10, 0], [10, 10], [0, 10]]]\n"
                   "  - id: plain\n"
                   "    uri: synthetic\n"
                   "  - id: bare\n"
                   "    uri: synthetic\n"
                   "    auto_targets: {}\n",
                   "a.yaml");
  EXPECT_FLOAT_EQ(c.pipeline.object_detector.min_score, 0.4f);
  const AutoTargetConfig& at = c.streams.at(0).auto_targets;
  EXPECT_TRUE(at.enabled);
  EXPECT_EQ(at.classes, (std::vector<std::string>{"person", "car"}));
  EXPECT_EQ(at.every_frames, 3);
  EXPECT_FLOAT_EQ(at.rules.start_score, 0.7f);
  EXPECT_DOUBLE_EQ(at.rules.not_seen_s, 2.5);
  EXPECT_EQ(at.rules.max_targets, 6);
  EXPECT_DOUBLE_EQ(at.rules.min_side, 12);
  EXPECT_DOUBLE_EQ(at.rules.reacquire_s, 1.5);
  ASSERT_EQ(at.rules.start_zones.size(), 1u);
  EXPECT_EQ(at.rules.start_zones[0].size(), 3u);
  EXPECT_EQ(at.rules.start_zones[0][2], cv::Point2d(640, 480));
  EXPECT_EQ(at.rules.no_start_zones.at(0).size(), 4u);
  EXPECT_FALSE(c.streams.at(1).auto_targets.enabled) << "off unless the section is there";
  EXPECT_TRUE(c.streams.at(2).auto_targets.enabled) << "the section alone turns them on";
  EXPECT_EQ(c.streams.at(2).auto_targets.classes, (std::vector<std::string>{"person"}));
}

TEST(Config, RefusesAutomaticTargetsThatCannotMeanAnything) {
  const auto with = [](const std::string& section) {
    return refusal("streams:\n  - id: s\n    uri: synthetic\n    auto_targets:\n" + section);
  };
  for (const auto& [section, expected] : std::vector<std::pair<std::string, std::string>>{
           {"      classes: []\n", "bad.yaml:5:16: streams[0].auto_targets.classes: expected a "
                                   "list of 1 to 80 class names"},
           {"      classes: person\n", "streams[0].auto_targets.classes: expected a list"},
           {"      classes: [[a]]\n", "streams[0].auto_targets.classes: expected a class name"},
           {"      every_frames: 0\n", "streams[0].auto_targets.every_frames: 0 is out of range"},
           {"      min_score: 1.5\n", "streams[0].auto_targets.min_score: 1.5 is out of range"},
           {"      not_seen_s: -1\n", "streams[0].auto_targets.not_seen_s: -1 is out of range"},
           {"      zones: [[[0, 0], [1, 1]]]\n",
            "streams[0].auto_targets.zones[0]: expected a polygon, a list of 3 to 64"},
           {"      zones: [[[0, 0], [1, 1], [2]]]\n",
            "streams[0].auto_targets.zones[0]: corner 3: expected [x, y]"},
           {"      zones: [[[0, 0], [1, 1], [.nan, 2]]]\n",
            "streams[0].auto_targets.zones[0]: '.nan' is not a number within"},
           {"      exclude_zones: [[[0, 0], [1, 1], [1e9, 2]]]\n",
            "streams[0].auto_targets.exclude_zones[0]: '1e9' is not a number within"},
           {"      zones: {a: 1}\n",
            "streams[0].auto_targets.zones: expected a list of at most 16"},
           {"      colour: red\n", "streams[0].auto_targets.colour: unknown key"},
       }) {
    const std::string e = with(section);
    EXPECT_NE(e.find(expected), std::string::npos) << section << " → " << e;
  }
  EXPECT_NE(refusal("object_detector:\n  backend: tpu\n" + std::string(kStream))
                .find("object_detector.backend: 'tpu' is not one of"),
            std::string::npos);
}

TEST(Config, RefusesOutOfRange) {
  const std::string e = refusal(std::string("tracker:\n  theta_d: 1.5\n") + kStream);
  EXPECT_NE(e.find("bad.yaml:2:12: tracker.theta_d: 1.5 is out of range [0, 1]"), std::string::npos)
      << e;
  const std::string k =
      refusal(std::string("tracker:\n  kalman:\n    velocity_damping: 0\n") + kStream);
  EXPECT_NE(k.find("tracker.kalman.velocity_damping: 0 is out of range"), std::string::npos) << k;
}

TEST(Config, TheFloorAndLifecycleKeysAreBounded) {
  for (const char* bad :
       {"predict_min_shift: -1", "second_search_gap: 1e300", "second_search_overlap: 2",
        "lost_crop_growth: 0.5", "lost_scan_tiles: 100000", "reacquire_score: -0.1",
        "merge_overlap: 1.5", "merge_after: -3", "lost_scan_after: .nan"}) {
    const std::string e = refusal(std::string("tracker:\n  ") + bad + "\n" + kStream);
    EXPECT_NE(e.find("bad.yaml:2:"), std::string::npos) << bad << ": " << e;
    EXPECT_NE(
        e.find(std::string("tracker.") + std::string(bad).substr(0, std::string(bad).find(':'))),
        std::string::npos)
        << bad << ": " << e;
  }
}

TEST(Config, RefusesADuplicateKeyAtAnyLevel) {
  const std::string top =
      refusal(std::string("tracker:\n  theta_d: 0.3\ntracker:\n  theta_d: 0.5\n") + kStream);
  EXPECT_NE(top.find("bad.yaml:3:1: tracker: duplicate key (first at line 1)"), std::string::npos)
      << top;
  const std::string nested =
      refusal(std::string("tracker:\n  theta_d: 0.3\n  theta_d: 0.5\n") + kStream);
  EXPECT_NE(nested.find("bad.yaml:3:3: tracker.theta_d: duplicate key (first at line 2)"),
            std::string::npos)
      << nested;
}

TEST(Config, RefusesAnEmptyUriAndSchemesThatAreNotRtsp) {
  const std::string empty = refusal("streams:\n  - id: a\n    uri: \"\"\n");
  EXPECT_NE(empty.find("streams[0].uri: must not be empty"), std::string::npos) << empty;
  for (const char* scheme : {"http", "ftp", "file"}) {
    const std::string e =
        refusal(std::string("streams:\n  - id: a\n    uri: ") + scheme + "://host/x\n");
    EXPECT_NE(e.find(std::string("scheme '") + scheme + "' is not supported"), std::string::npos)
        << e;
  }
}

TEST(Config, RefusesAMetricsAddressThatIsNotOne) {
  const std::string e = refusal(std::string("metrics:\n  address: 999.1.1.1\n") + kStream);
  EXPECT_NE(e.find("metrics.address: '999.1.1.1' is not an IPv4 address"), std::string::npos) << e;
}

TEST(Config, RefusesASyntheticSceneTooLargeToAllocate) {
  const std::string e =
      refusal("streams:\n  - id: a\n    uri: synthetic\n    synthetic:\n      pan_px: 900\n");
  EXPECT_NE(e.find("synthetic.pan_px: with shake_px and frames this needs a world of"),
            std::string::npos)
      << e;
}

TEST(Config, RefusesAStreamIdLongerThanTheBound) {
  const std::string e =
      refusal("streams:\n  - id: " + std::string(200, 'c') + "\n    uri: synthetic\n");
  EXPECT_NE(e.find("is 200 bytes long, more than the 128 allowed"), std::string::npos) << e;
}

TEST(Config, RefusesHostileValuesOfTheNewTrackerKeys) {
  for (const char* bad : {"mix_power: 99", "mix_power: -1", "scale_alpha: 2", "scale_beta: -0.5",
                          "max_growth: 1e300", "predict_scale: sometimes"}) {
    const std::string e = refusal(std::string("tracker:\n  ") + bad + "\n" + kStream);
    const std::string key =
        std::string("tracker.") + std::string(bad).substr(0, std::string(bad).find(':'));
    EXPECT_NE(e.find(key + ": "), std::string::npos) << bad << " → " << e;
  }
}

// The robust fit's switch: read where given, refused naming
// its path and line when it is not a boolean.
TEST(Config, ReadsTheRobustFitAndRefusesAValueThatIsNotABoolean) {
  const ServerConfig c = parse_config(
      std::string("tracker:\n  camera_motion:\n    lo_ransac: true\n") + kStream, "f.yaml");
  EXPECT_TRUE(c.tracker.motion.lo_ransac);
  for (const char* bad : {"7", "maybe", "[true]", "{a: 1}", "\"\""}) {
    const std::string e =
        refusal(std::string("tracker:\n  camera_motion:\n    lo_ransac: ") + bad + "\n" + kStream);
    EXPECT_NE(e.find("bad.yaml:3:"), std::string::npos) << bad << " → " << e;
    EXPECT_NE(e.find("tracker.camera_motion.lo_ransac: "), std::string::npos) << bad << " → " << e;
  }
}

// The level of the reference's corners and the refit's rounds:
// read where given, refused outside their ranges (0-3, 0-10) or when not an
// integer, naming the path and line.
TEST(Config, ReadsTheCornerLevelAndRefitRoundsAndRefusesValuesOutsideTheirRanges) {
  for (const auto& [key, good, out_of_range] :
       {std::tuple{"corner_level", 2, "4"}, std::tuple{"refit_rounds", 3, "11"}}) {
    const ServerConfig c = parse_config(std::string("tracker:\n  camera_motion:\n    ") + key +
                                            ": " + std::to_string(good) + "\n" + kStream,
                                        "f.yaml");
    EXPECT_EQ(std::string(key) == "corner_level" ? c.tracker.motion.corner_level
                                                 : c.tracker.motion.refit_rounds,
              good);
    for (const char* bad :
         {"-1", out_of_range, "1.5", "one", "[1]", "{a: 1}", "\"\"", "99999999999999"}) {
      const std::string e = refusal(std::string("tracker:\n  camera_motion:\n    ") + key + ": " +
                                    bad + "\n" + kStream);
      EXPECT_NE(e.find("bad.yaml:3:"), std::string::npos) << key << " " << bad << " → " << e;
      EXPECT_NE(e.find(std::string("tracker.camera_motion.") + key + ": "), std::string::npos)
          << bad << " → " << e;
    }
  }
}

TEST(Config, RefusesBadEnumValue) {
  const std::string e = refusal(std::string("detector:\n  backend: tpu\n") + kStream);
  EXPECT_NE(
      e.find("detector.backend: 'tpu' is not one of auto, xnnpack, opencv, opencl, cuda, cpu"),
      std::string::npos)
      << e;
}

TEST(Config, RefusesBadStreams) {
  EXPECT_NE(refusal("server:\n  log_interval_s: 1\n").find("streams: expected a non-empty list"),
            std::string::npos);
  const std::string missing = refusal("streams:\n  - id: cam\n");
  EXPECT_NE(missing.find("bad.yaml:2:5: streams[0]: missing the required key 'uri'"),
            std::string::npos)
      << missing;
  const std::string dup =
      refusal("streams:\n  - id: a\n    uri: synthetic\n  - id: a\n    uri: synthetic\n");
  EXPECT_NE(dup.find("bad.yaml:4:9: streams[1].id: 'a' is used by another stream"),
            std::string::npos)
      << dup;
  const std::string box =
      refusal("streams:\n  - id: a\n    uri: synthetic\n    targets:\n      - box: [1, 2, 0, 4]\n");
  EXPECT_NE(box.find("bad.yaml:5:14: streams[0].targets[0].box: w and h must be > 0"),
            std::string::npos)
      << box;
  const std::string nan = refusal(
      "streams:\n  - id: a\n    uri: synthetic\n    targets:\n      - box: [1, .nan, 3, 4]\n");
  EXPECT_NE(nan.find("streams[0].targets[0].box: '.nan' is not a finite number"), std::string::npos)
      << nan;
  const std::string transport =
      refusal("streams:\n  - id: a\n    uri: rtsp://x/y\n    rtsp_transport: http\n");
  EXPECT_NE(transport.find("streams[0].rtsp_transport: 'http' is not one of tcp, udp"),
            std::string::npos)
      << transport;
}

// Initial boxes: never negative or beyond any frame; for the synthetic
// scene (whose size is known) inside its frame. Other sources' boxes are
// checked against their first frame (LivePipeline tests).
TEST(Config, RefusesInitialBoxesOutsideTheFrame) {
  const auto with_box = [](const std::string& uri, const std::string& box) {
    return refusal("streams:\n  - id: a\n    uri: " + uri + "\n    targets:\n      - box: " + box +
                   "\n");
  };
  const std::string neg = with_box("/tmp/x.mp4", "[-5, 10, 20, 20]");
  EXPECT_NE(neg.find("bad.yaml:5:14: streams[0].targets[0].box: x and y must be >= 0"),
            std::string::npos)
      << neg;
  const std::string huge = with_box("/tmp/x.mp4", "[8906, 8957, 100000, 20]");
  EXPECT_NE(huge.find("streams[0].targets[0].box: lies beyond 16384 px"), std::string::npos)
      << huge;
  const std::string scene = with_box("synthetic", "[8906, 8957, 40, 40]");
  EXPECT_NE(scene.find("streams[0].targets[0].box: is not inside the 640x480 frame"),
            std::string::npos)
      << scene;
  EXPECT_NO_THROW(parse_config(
      "streams:\n  - id: a\n    uri: synthetic\n    targets:\n      - box: [600, 440, 40, 40]\n",
      "ok.yaml"));
}

TEST(Config, RefusesLabelsAndIdsThatWouldForgeLogLines) {
  const std::string esc = refusal("streams:\n  - id: a\n    uri: synthetic\n    targets:\n"
                                  "      - box: [1, 2, 30, 40]\n        label: \"x\\e[2J\"\n");
  EXPECT_NE(esc.find("streams[0].targets[0].label: holds a control character (byte 1)"),
            std::string::npos)
      << esc;
  const std::string id = refusal("streams:\n  - id: \"cam\\nfake\"\n    uri: synthetic\n");
  EXPECT_NE(id.find("streams[0].id: holds a control character"), std::string::npos) << id;
  const std::string long_label =
      refusal("streams:\n  - id: a\n    uri: synthetic\n    targets:\n      - box: [1, 2, 30, "
              "40]\n        label: " +
              std::string(100, 'x') + "\n");
  EXPECT_NE(long_label.find("label: is 100 bytes long, more than the 64 allowed"),
            std::string::npos)
      << long_label;
}

TEST(Config, RefusesTooManyTargets) {
  const std::string e =
      refusal("pipeline:\n  max_targets_per_stream: 1\nstreams:\n  - id: a\n    uri: synthetic\n"
              "    targets:\n      - box: [1, 2, 3, 4]\n      - box: [5, 6, 7, 8]\n");
  EXPECT_NE(e.find("streams[0].targets: 2 targets, over pipeline.max_targets_per_stream (1)"),
            std::string::npos)
      << e;
}

TEST(Config, RefusesInvalidYaml) {
  const std::string e = refusal("streams: [\n  - id: a\n");
  EXPECT_NE(e.find("bad.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("not valid YAML"), std::string::npos) << e;
}

// A second document is found by its marker, never by parsing every document:
// yaml-cpp's LoadAll loops for ever on this 50-byte text (found by fuzzing).
TEST(Config, TheSecondDocumentCheckReadsMarkersAndEndsOnTextThatHangsLoadAll) {
  EXPECT_FALSE(
      holds_a_second_yaml_document(",web:\n web:\n  port: 1\n  port: 2 port: 1\n  port: 2\n"));
  EXPECT_FALSE(holds_a_second_yaml_document("---\nstreams: []\n...\n# done\n"));
  EXPECT_FALSE(holds_a_second_yaml_document("a: |\n  ---not a marker\n"));
  EXPECT_TRUE(holds_a_second_yaml_document("a: 1\n---\nb: 2\n"));
  EXPECT_TRUE(holds_a_second_yaml_document("--- a\n--- b\n"));
  EXPECT_TRUE(holds_a_second_yaml_document("a: 1\n...\nb: 2\n"));
}

// A second YAML document would be ignored without a word, in a config file
// and in an add-stream entry (the HTTP API's POST /api/streams): refused.
TEST(Config, RefusesASecondYamlDocument) {
  const std::string e = refusal("streams:\n  - id: a\n    uri: synthetic\n---\nserver: {}\n");
  EXPECT_NE(e.find("bad.yaml: holds more than one YAML document"), std::string::npos) << e;
  try {
    parse_stream_entry("id: a\nuri: synthetic\n---\nid: b\nuri: synthetic\n", "add-stream", ".");
    FAIL() << "an entry of two documents was accepted";
  } catch (const ConfigError& x) {
    EXPECT_NE(std::string(x.what()).find("add-stream: holds more than one YAML document"),
              std::string::npos)
        << x.what();
  }
}

TEST(Config, MissingFileIsNamed) {
  try {
    load_config("/nonexistent/motiontrack.yaml");
    FAIL() << "accepted a missing file";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/motiontrack.yaml: cannot open"),
              std::string::npos);
  }
}

TEST(Config, NamedDetectorWithoutModelsIsRefused) {
  ServerConfig c = parse_config(std::string("detector:\n  kind: nanotrack-v3\n  models: "
                                            "/nonexistent\n") +
                                    kStream,
                                "d.yaml");
  EXPECT_THROW(resolve_detector(c), ConfigError);
  ServerConfig n = parse_config(std::string("detector:\n  kind: ncc\n") + kStream, "n.yaml");
  EXPECT_NE(resolve_detector(n).find("ncc"), std::string::npos);
  EXPECT_EQ(n.detector.kind, DetectorKind::Ncc);
}

// DDS Security's files are checked when the config is read (so --check
// finds a missing one), naming the key and the file.
TEST(Config, RefusesADdsSecurityFolderWithoutItsFiles) {
  const std::string e =
      refusal(std::string("dds:\n  security:\n    dir: /nonexistent-dir\n") + kStream);
  EXPECT_NE(e.find("dds.security.dir"), std::string::npos) << e;
  EXPECT_NE(e.find("/nonexistent-dir/identity_ca.pem not found"), std::string::npos) << e;
}

// A folder name the system itself refuses (a component longer than NAME_MAX,
// found by fuzz_server_config) is a refusal too, not an exception that ends
// the process.
TEST(Config, RefusesADdsSecurityFolderNameTheSystemCannotLookUp) {
  const std::string e =
      refusal("dds:\n  security:\n    dir: /" + std::string(5000, 'a') + "\n" + kStream);
  EXPECT_NE(e.find("dds.security.dir"), std::string::npos) << e;
  EXPECT_NE(e.find("not found"), std::string::npos) << e;
}

} // namespace motiontrack
