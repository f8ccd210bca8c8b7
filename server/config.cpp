#include "server/config.h"

#include "net/participant.h"

#include "net/limits.h"
#include "pipeline/scene/synthetic_scene.h"

#include <arpa/inet.h>

#include <algorithm>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "pipeline/common/data_paths.h"
#include "pipeline/detect/model_files.h"
#include "pipeline/detect/object_detector.h"
#include "pipeline/track/tracker_options.h"

namespace motiontrack {

namespace {

namespace fs = std::filesystem;
using Section = YamlSection;

constexpr double kBig = 1e9;

// The object detector of the streams with automatic targets (its model
// comes from the models folder, as NanoTrack's does).
void read_object_detector(Section s, ObjectDetectorParams& o) {
  s.get("backend", o.backend, {"auto", "xnnpack", "opencv"});
  s.get("min_score", o.min_score, 0.01, 1);
  s.get("nms_iou", o.nms_iou, 0.05, 1);
  s.finish();
}

void read_detector(Section s, ServerConfig& c) {
  s.get("kind", c.detector_kind, {"auto", "nanotrack-v2", "nanotrack-v3", "ncc"});
  s.get("models", c.detector.model_dir);
  s.get("backend", c.detector.backend, {"auto", "xnnpack", "opencv", "opencl", "cuda", "cpu"});
  s.get("window_influence", c.detector.window_influence, -1, 1);
  s.get("penalty_k", c.detector.penalty_k, -1, 10);
  s.get("lr", c.detector.lr, -1, 1);
  s.finish();
}

constexpr double kMaxFrameSide = 16384; // far beyond surveillance video (8K is 7680 wide)

Box read_box(const Section& parent, const YAML::Node& n, const std::string& key) {
  if (!n.IsSequence() || n.size() != 4)
    parent.fail(n, key, "expected [x, y, w, h], found " + yaml_show(n));
  double v[4];
  for (int i = 0; i < 4; ++i) {
    try {
      v[i] = n[i].as<double>();
    } catch (const YAML::Exception&) {
      parent.fail(n[i], key, "expected a number, found " + yaml_show(n[i]));
    }
    if (!std::isfinite(v[i]))
      parent.fail(n[i], key, yaml_show(n[i]) + " is not a finite number");
  }
  if (v[2] <= 0 || v[3] <= 0)
    parent.fail(n, key, "w and h must be > 0");
  // Frame coordinates: never negative, and no frame is larger than the
  // biggest a source may have (the frame itself is checked on its first frame).
  if (v[0] < 0 || v[1] < 0)
    parent.fail(n, key, "x and y must be >= 0 (frame pixels)");
  if (v[0] + v[2] > kMaxFrameSide || v[1] + v[3] > kMaxFrameSide)
    parent.fail(n, key,
                "lies beyond " + std::to_string(int(kMaxFrameSide)) + " px, larger than any frame");
  return {v[0], v[1], v[2], v[3]};
}

constexpr int kSyntheticStreamFrames = 250;

// A stream's id: required, not empty, printable and bounded.
std::string read_stream_id(Section& s) {
  std::string id_text;
  const YAML::Node id = s.child("id");
  if (!id)
    s.fail(s.node(), "missing the required key 'id'");
  s.get("id", id_text);
  if (id_text.empty())
    s.fail(id, "id", "must not be empty");
  if (const std::string why = net::text_problem(id_text, net::kMaxStreamIdLength); !why.empty())
    s.fail(id, "id", why);
  return id_text;
}

// A stream's uri: required, bounded, and a path, rtsp://, /dev/videoN or
// synthetic.
std::string read_uri(Section& s) {
  std::string u;
  const YAML::Node uri = s.child("uri");
  if (!uri)
    s.fail(s.node(), "missing the required key 'uri' (a path, rtsp://..., /dev/videoN or "
                     "synthetic)");
  s.get("uri", u);
  if (u.empty())
    s.fail(uri, "uri", "must not be empty (a path, rtsp://..., /dev/videoN or synthetic)");
  if (const std::string why = net::text_problem(u, net::kMaxUriLength); !why.empty())
    s.fail(uri, "uri", why);
  if (const auto sep = u.find("://"); sep != std::string::npos) {
    // Only RTSP comes over a network; anything else would be read as a
    // mangled local path and fail at run time, not here.
    const std::string scheme = u.substr(0, sep);
    if (scheme != "rtsp" && scheme != "rtsps")
      s.fail(uri, "uri",
             "scheme '" + scheme.substr(0, 16) +
                 "' is not supported (rtsp://, a path, /dev/videoN or synthetic)");
  }
  return u;
}

// A path-like uri of a file or folder source, taken from the config file's
// folder when relative.
std::string uri_beside_config(const SourceParams& source, const fs::path& base) {
  const std::string& u = source.uri;
  const bool path_like = u != "synthetic" && u.rfind("rtsp://", 0) != 0 &&
                         u.rfind("rtsps://", 0) != 0 && u.rfind("/dev/", 0) != 0;
  if (path_like && fs::path(u).is_relative() &&
      (source.kind == SourceKind::Auto || source.kind == SourceKind::File ||
       source.kind == SourceKind::Folder))
    return (base / u).lexically_normal().string();
  return u;
}

void read_reconnect(Section r, ReconnectParams& rp) {
  r.get("initial_s", rp.initial_s, 0.01, 3600);
  r.get("max_s", rp.max_s, 0.01, 3600);
  r.get("factor", rp.factor, 1, 10);
  r.get("jitter", rp.jitter, 0, 1);
  r.get("max_attempts", rp.max_attempts, 0, kBig);
  r.finish();
  if (rp.max_s < rp.initial_s)
    r.fail(r.child("max_s"), "max_s", "must be >= initial_s");
}

// The synthetic scene's keys; `track_targets` says whether its own targets
// are tracked.
void read_synthetic(Section y, SyntheticSceneParams& sp, bool& track_targets) {
  y.get("width", sp.width, 64, 8192);
  y.get("height", sp.height, 64, 8192);
  y.get("targets", sp.targets, 0, 64);
  y.get("frames", sp.frames, 1, kBig);
  y.get("seed", sp.seed, 0, 4294967295.0);
  y.get("shake_px", sp.shake_px, 0, 1000);
  y.get("pan_px", sp.pan_px, 0, 1000);
  y.get("target_speed", sp.target_speed, 0, 1000);
  y.get("track_targets", track_targets);
  y.finish();
  // The scene allocates its whole world up front: bounded here, not at run
  // time in the capture thread.
  if (SyntheticScene::world_pixels(sp) > SyntheticScene::kMaxWorldPixels) {
    const YAML::Node at = y.child("pan_px") ? y.child("pan_px") : y.node();
    y.fail(at, "pan_px",
           "with shake_px and frames this needs a world of " +
               std::to_string(int(SyntheticScene::world_pixels(sp) / 1e6)) +
               " Mpx, more than the 64 allowed");
  }
}

// The initial targets: boxes (inside the scene's frame for the synthetic
// source, whose size is known now) and labels.
void read_targets(Section& s, const SourceParams& source, bool synthetic,
                  std::vector<InitialTarget>& out) {
  const YAML::Node targets = s.child("targets");
  if (targets) {
    if (!targets.IsSequence())
      s.fail(targets, "targets", "expected a list of {box: [x, y, w, h], label: ...}");
    for (size_t i = 0; i < targets.size(); ++i) {
      Section t(targets[i], s.key_path("targets[" + std::to_string(i) + "]"), s.file());
      const YAML::Node box = t.child("box");
      if (!box)
        t.fail(targets[i], "missing the required key 'box'");
      InitialTarget it;
      it.box = read_box(t, box, "box");
      if (synthetic) {
        // The synthetic scene's frame size is known now; others are checked
        // on their first frame.
        const auto& sp = source.synthetic;
        if (!clipped_to_frame(it.box, sp.width, sp.height))
          t.fail(box, "box",
                 "is not inside the " + std::to_string(sp.width) + "x" + std::to_string(sp.height) +
                     " frame of the synthetic scene");
      }
      t.get("label", it.label);
      if (const std::string why = net::text_problem(it.label, net::kMaxLabelLength); !why.empty())
        t.fail(t.child("label"), "label", why);
      t.finish();
      out.push_back(it);
    }
  }
}

// A zone: a list of at least three [x, y] corners in frame pixels.
Zone read_zone(const Section& parent, const YAML::Node& n, const std::string& key) {
  constexpr size_t kMaxCorners = 64;
  if (!n.IsSequence() || n.size() < 3 || n.size() > kMaxCorners)
    parent.fail(n, key,
                "expected a polygon, a list of 3 to " + std::to_string(kMaxCorners) +
                    " [x, y] corners, found " + yaml_show(n));
  Zone zone;
  for (size_t i = 0; i < n.size(); ++i) {
    const YAML::Node& c = n[i];
    if (!c.IsSequence() || c.size() != 2)
      parent.fail(c, key,
                  "corner " + std::to_string(i + 1) + ": expected [x, y], found " + yaml_show(c));
    double v[2];
    for (int j = 0; j < 2; ++j) {
      try {
        v[j] = c[j].as<double>();
      } catch (const YAML::Exception&) {
        parent.fail(c[j], key, "expected a number, found " + yaml_show(c[j]));
      }
      if (!std::isfinite(v[j]) || std::abs(v[j]) > kMaxFrameSide)
        parent.fail(c[j], key,
                    yaml_show(c[j]) + " is not a number within ±" +
                        std::to_string(int(kMaxFrameSide)) + " px");
    }
    zone.push_back({v[0], v[1]});
  }
  return zone;
}

std::vector<Zone> read_zones(Section& s, const std::string& key) {
  constexpr size_t kMaxZones = 16;
  std::vector<Zone> zones;
  const YAML::Node list = s.child(key);
  if (!list)
    return zones;
  if (!list.IsSequence() || list.size() > kMaxZones)
    s.fail(list, key,
           "expected a list of at most " + std::to_string(kMaxZones) +
               " polygons (each a list of [x, y] corners), found " + yaml_show(list));
  for (size_t i = 0; i < list.size(); ++i)
    zones.push_back(read_zone(s, list[i], key + "[" + std::to_string(i) + "]"));
  return zones;
}

// Automatic targets: the section's presence turns them on (enabled: false
// keeps the section and turns them off).
void read_auto_targets(Section s, AutoTargetConfig& at) {
  if (!s.node())
    return;
  at.enabled = true;
  s.get("enabled", at.enabled);
  if (const YAML::Node classes = s.child("classes")) {
    constexpr size_t kMaxClasses = 80;
    if (!classes.IsSequence() || classes.size() == 0 || classes.size() > kMaxClasses)
      s.fail(classes, "classes",
             "expected a list of 1 to " + std::to_string(kMaxClasses) +
                 " class names (e.g. [person, car]), found " + yaml_show(classes));
    at.classes.clear();
    at.classes_from = yaml_where(s.file(), classes.Mark()) + ": " + s.key_path("classes");
    for (const auto& c : classes) {
      if (!c.IsScalar())
        s.fail(c, "classes", "expected a class name, found " + yaml_show(c));
      if (const std::string why = net::text_problem(c.Scalar(), net::kMaxLabelLength); !why.empty())
        s.fail(c, "classes", why);
      at.classes.push_back(c.Scalar());
    }
  }
  s.get("every_frames", at.every_frames, 1, 10000);
  auto& r = at.rules;
  s.get("min_score", r.start_score, 0, 1);
  s.get("not_seen_s", r.not_seen_s, 0.01, 3600);
  s.get("max_targets", r.max_targets, 1, 10000);
  s.get("min_size", r.min_side, 1, kMaxFrameSide);
  s.get("reacquire_s", r.reacquire_s, 0, 60);
  r.start_zones = read_zones(s, "zones");
  r.no_start_zones = read_zones(s, "exclude_zones");
  s.finish();
}

StreamParams read_stream(Section s, const fs::path& base) {
  StreamParams p;
  p.id = read_stream_id(s);
  p.source.uri = read_uri(s);
  std::string kind = "auto";
  s.get("kind", kind, {"auto", "file", "rtsp", "v4l2", "folder", "synthetic"});
  p.source.kind = source_kind_from_string(kind);
  s.get("rtsp_transport", p.source.rtsp_transport, {"tcp", "udp"});
  s.get("fps", p.source.fps, 0, 1000);
  // A stream entry's defaults are the ones configs/default.yaml shows: the
  // synthetic scene is a demo camera (paced, 250 frames, its targets
  // tracked unless targets are given); files and folders run as fast as
  // the pipeline goes, every frame processed.
  const bool synthetic = resolve_kind(p.source) == SourceKind::Synthetic;
  p.source.realtime = synthetic;
  p.source.synthetic.frames = kSyntheticStreamFrames;
  s.get("realtime", p.source.realtime);
  s.get("loop", p.source.loop);
  s.get("open_timeout_s", p.source.open_timeout_s, 0.1, 600);
  s.get("read_timeout_s", p.source.read_timeout_s, 0.1, 600);
  s.get("masks", p.masks);
  std::string mask_method = mask_method_name(p.mask_method);
  s.get("standby", p.standby);
  s.get("mask_method", mask_method, {"colour", "grabcut"});
  p.mask_method = parse_mask_method(mask_method);
  p.source.uri = uri_beside_config(p.source, base);

  read_reconnect(s.section("reconnect"), p.reconnect);
  read_auto_targets(s.section("auto_targets"), p.auto_targets);
  bool track_scene_targets = synthetic && !s.child("targets");
  read_synthetic(s.section("synthetic"), p.source.synthetic, track_scene_targets);
  read_targets(s, p.source, synthetic, p.targets);
  if (track_scene_targets) {
    if (resolve_kind(p.source) != SourceKind::Synthetic)
      s.fail(s.node(), "synthetic.track_targets is only for the synthetic source");
    const SyntheticScene scene(p.source.synthetic);
    int n = 0;
    for (const Box& b : scene.truth(0))
      p.targets.push_back({b, "synthetic-" + std::to_string(++n)});
  }
  s.finish();
  return p;
}

void read_server(Section s, const std::string& name, ServerConfig& c) {
  s.get("log_interval_s", c.log_interval_s, 0, 3600);
  s.get("exit_when_done", c.exit_when_done);
  s.get("name", c.name);
  if (const std::string why = net::text_problem(c.name, net::kMaxServerNameLength); !why.empty())
    s.fail(s.child("name"), "name", why);
  s.get("state_file", c.state_file);
  c.state_file = s.path_beside_file(
      c.state_file.empty() ? fs::path(name).stem().string() + ".streams.yaml" : c.state_file);
  s.finish();
}

void read_metrics(Section s, MetricsConfig& m) {
  s.get("enabled", m.enabled);
  s.get("address", m.address);
  // civetweb binds something else when given an address that does not
  // parse, so it is checked here: a dotted IPv4 address.
  if (in_addr a{}; inet_pton(AF_INET, m.address.c_str(), &a) != 1)
    s.fail(s.child("address"), "address",
           "'" + m.address.substr(0, 64) + "' is not an IPv4 address (e.g. 127.0.0.1)");
  s.get("port", m.port, 0, 65535);
  s.finish();
}

void read_dds(Section s, DdsConfig& d) {
  s.get("enabled", d.enabled);
  s.get("config", d.config);
  s.get("reliable_tracks", d.qos.reliable_tracks);
  s.get("track_history", d.qos.track_history, 1, 10000);
  s.get("deadline_s", d.qos.deadline_s, 0.01, 3600);
  s.get("liveliness_s", d.qos.liveliness_s, 0.01, 3600);
  s.get("status_interval_s", d.status_interval_s, 0.05, 3600);
  s.get("wait_for_readers_s", d.wait_for_readers_s, 0, 3600);
  s.get("domain", d.domain, 0, 232); // the DDS spec's range with the default port mapping
  {
    Section ps = s.section("preview");
    auto& pv = d.preview;
    ps.get("enabled", pv.enabled);
    ps.get("max_width", pv.max_width, 16, 8192);
    ps.get("max_height", pv.max_height, 16, 8192);
    ps.get("quality", pv.quality, 1, 100);
    ps.get("fps", pv.fps, 0.1, 120);
    ps.finish();
  }
  {
    // DDS Security: every file checked here, so that --check catches a
    // missing one, not the start.
    Section ss = s.section("security");
    auto& sec = d.security;
    ss.get("dir", sec.dir);
    ss.get("identity", sec.identity);
    if (!sec.dir.empty()) {
      sec.dir = ss.path_beside_file(sec.dir);
      if (const std::string why = net::security_problem(sec); !why.empty())
        ss.fail(ss.child("dir"), "dir", why);
    }
    ss.finish();
  }
  s.finish();
  if (d.config.find('<') == std::string::npos) // not the XML itself
    d.config = s.path_beside_file(d.config);
}

void read_pipeline(Section s, ServerConfig& c) {
  auto& p = c.pipeline;
  s.get("workers", p.workers, 0, 256);
  s.get("queue_capacity", p.queue_capacity, 1, 64);
  s.get("capture_queue", p.capture_queue, 1, 4096);
  std::string drop = "newest";
  s.get("drop_policy", drop, {"newest", "queue"});
  p.drop_policy = drop == "newest" ? DropPolicy::Newest : DropPolicy::Queue;
  s.get("max_streams", p.max_streams, 1, 4096);
  s.get("max_targets_per_stream", p.max_targets_per_stream, 1, 100000);
  s.get("max_targets", p.max_targets, 1, 1000000);
  s.get("fail_after_faulty_frames", p.fail_after_faulty_frames, 0, 1000000);
  s.get("opencv_threads", c.opencv_threads, 0, 256);
  s.finish();
}

// The streams list, each entry read by read_stream(), and the limits of
// the pipeline section checked on the whole.
void read_streams(Section& top, const YAML::Node& root, const std::string& name, ServerConfig& c) {
  const fs::path base = fs::path(name).parent_path();
  const YAML::Node streams = top.child("streams");
  if (!streams || !streams.IsSequence() || streams.size() == 0)
    top.fail(streams ? streams : root, "streams", "expected a non-empty list of streams");
  std::set<std::string> ids;
  int total = 0;
  for (size_t i = 0; i < streams.size(); ++i) {
    Section s(streams[i], "streams[" + std::to_string(i) + "]", c.file);
    StreamParams sp = read_stream(s, base);
    if (!ids.insert(sp.id).second)
      s.fail(s.child("id"), "id", "'" + sp.id + "' is used by another stream");
    if (int(sp.targets.size()) > c.pipeline.max_targets_per_stream)
      s.fail(s.child("targets"), "targets",
             std::to_string(sp.targets.size()) +
                 " targets, over pipeline.max_targets_per_stream (" +
                 std::to_string(c.pipeline.max_targets_per_stream) + ")");
    total += int(sp.targets.size());
    c.streams.push_back(std::move(sp));
  }
  if (int(c.streams.size()) > c.pipeline.max_streams)
    top.fail(streams, "streams",
             std::to_string(c.streams.size()) + " streams, over pipeline.max_streams (" +
                 std::to_string(c.pipeline.max_streams) + ")");
  if (total > c.pipeline.max_targets)
    top.fail(streams, "streams",
             std::to_string(total) + " targets in all, over pipeline.max_targets (" +
                 std::to_string(c.pipeline.max_targets) + ")");
}

} // namespace

ServerConfig parse_config(const std::string& text, const std::string& name) {
  const YAML::Node root = read_yaml(text, name);
  ServerConfig c;
  c.file = name;
  Section top(root, "", c.file);
  read_server(top.section("server"), name, c);
  read_metrics(top.section("metrics"), c.metrics);
  read_dds(top.section("dds"), c.dds);
  read_pipeline(top.section("pipeline"), c);
  read_detector(top.section("detector"), c);
  read_object_detector(top.section("object_detector"), c.pipeline.object_detector);
  read_tracker_section(top.section("tracker"), c.tracker);
  read_streams(top, root, name, c);
  top.finish();
  return c;
}

StreamParams parse_stream_entry(const std::string& text, const std::string& name,
                                const std::string& base_dir) {
  const YAML::Node root = read_yaml(text, name);
  if (!root || !root.IsMap())
    throw ConfigError(name + ": expected a stream entry (a map with id and uri), found " +
                      yaml_show(root));
  return read_stream(Section(root, "stream", name), fs::path(base_dir));
}

ServerConfig load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw ConfigError(path + ": cannot open the config file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path);
}

// The classes the streams' automatic targets ask for, checked against the
// object detector's list (its coco.names) here, so that --check and a
// start refuse an unknown one by its file and line like any other key.
// (The pipeline checks them again against the model it loads, and checks
// a stream added at runtime.)
void check_auto_target_classes(const ServerConfig& c) {
  std::vector<std::string> names;
  for (const StreamParams& s : c.streams) {
    if (!s.auto_targets.enabled)
      continue;
    if (names.empty()) {
      const fs::path file = fs::path(c.pipeline.object_detector.model_dir) / "coco.names";
      try {
        names = read_class_names(file.string());
      } catch (const std::exception& e) {
        throw ConfigError(c.file + ": streams with auto_targets need the object detector (" +
                          e.what() + ")");
      }
    }
    if (const std::string why = unknown_class(names, s.auto_targets.classes); !why.empty())
      throw ConfigError(s.auto_targets.classes_from + ": " + why);
  }
}

std::string resolve_detector(ServerConfig& c) {
  const std::string models = resolve_models_dir(c.detector.model_dir);
  std::string kind = c.detector_kind;
  std::string why;
  const auto has = [&](const std::string& k) {
    return !models.empty() && has_nanotrack_model(fs::path(models) / k);
  };
  if (kind == "auto") {
    kind = has("nanotrack-v2") ? "nanotrack-v2" : "ncc";
    why = kind == "ncc" ? "no NanoTrack models found (detector.models, MOTIONTRACK_MODELS or "
                          "the repository's models/); using the model-free NCC detector"
                        : "NanoTrack models found in " + models;
  } else {
    why = "chosen by " + c.file + " (detector.kind)";
    if (kind != "ncc" && !has(kind))
      throw ConfigError(c.file + ": detector.kind: " + kind + " needs " +
                        (models.empty() ? std::string("a models folder (detector.models or "
                                                      "MOTIONTRACK_MODELS)")
                                        : (fs::path(models) / kind).string() +
                                              " with backbone.onnx and upstream-head.onnx") +
                        ", which is not there");
  }
  c.detector.kind = parse_detector_kind(kind);
  if (!models.empty())
    c.pipeline.object_detector.model_dir = (fs::path(models) / "yolox-nano").string();
  check_auto_target_classes(c);
  if (kind == "ncc")
    return "detector: ncc (" + why + ")";
  c.detector.model_dir = (fs::path(models) / kind).string();
  // Every worker gets the same backend: templates pass between them.
  std::string backend_why;
  try {
    c.detector.backend = resolve_detector_backend(c.detector, &backend_why);
  } catch (const std::exception& e) {
    throw ConfigError(c.file + ": detector.backend: " + e.what());
  }
  return "detector: " + kind + " on " + c.detector.backend + " (" + why +
         (backend_why.empty() ? "" : "; " + backend_why) + ")";
}

} // namespace motiontrack
