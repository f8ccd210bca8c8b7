#include "server/config.h"

#include "net/participant.h"

#include "net/limits.h"
#include "pipeline/synthetic_scene.h"

#include <arpa/inet.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "pipeline/data_paths.h"
#include "pipeline/model_files.h"

namespace motiontrack {

namespace {

namespace fs = std::filesystem;

std::string where(const std::string& file, const YAML::Mark& m) {
  if (m.line < 0)
    return file;
  return file + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
}

} // namespace

YAML::Node read_yaml(const std::string& text, const std::string& name) {
  // A second document would be ignored without a word: refused instead.
  if (net::holds_a_second_yaml_document(text))
    throw ConfigError(name + ": holds more than one YAML document (a second after ---); one is "
                             "read, so one is allowed");
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(where(name, e.mark) + ": not valid YAML: " + e.msg);
  }
}

namespace {

std::string show(const YAML::Node& n) {
  if (n.IsScalar())
    return "'" + n.Scalar() + "'";
  if (n.IsSequence())
    return "a list";
  if (n.IsMap())
    return "a map";
  return "null";
}

// One YAML map being read into a params struct: each get() names a key it
// knows; finish() refuses any key no get() asked for.
class Section {
public:
  Section(const YAML::Node& node, std::string path, const std::string& file)
      : node_(node), path_(std::move(path)), file_(file) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      fail(node_, "expected a map, found " + show(node_));
    // yaml-cpp keeps both of two equal keys and lookups find the first, so
    // a repeated key would silently lose its second value: refused.
    if (node_ && node_.IsMap()) {
      std::map<std::string, YAML::Mark> seen;
      for (const auto& kv : node_) {
        const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : show(kv.first);
        const auto [it, fresh] = seen.emplace(k, kv.first.Mark());
        if (!fresh)
          throw ConfigError(where(file_, kv.first.Mark()) + ": " + key_path(k) +
                            ": duplicate key (first at line " +
                            std::to_string(it->second.line + 1) + ")");
      }
    }
  }

  [[noreturn]] void fail(const YAML::Node& at, const std::string& key,
                         const std::string& msg) const {
    throw ConfigError(where(file_, at.Mark()) + ": " + key_path(key) + ": " + msg);
  }
  [[noreturn]] void fail(const YAML::Node& at, const std::string& msg) const {
    throw ConfigError(where(file_, at.Mark()) + ": " + (path_.empty() ? "(top level)" : path_) +
                      ": " + msg);
  }

  std::string key_path(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

  YAML::Node child(const std::string& key) {
    known_.insert(key);
    if (!node_ || !node_.IsMap())
      return YAML::Node(YAML::NodeType::Undefined); // YAML::Node() would be a defined null
    // Through a const node: a non-const operator[] would add the key.
    const YAML::Node& map = node_;
    return map[key];
  }

  Section section(const std::string& key) { return Section(child(key), key_path(key), file_); }

  void get(const std::string& key, bool& out) {
    const YAML::Node n = child(key);
    if (!n)
      return;
    try {
      out = n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(n, key, "expected true or false, found " + show(n));
    }
  }

  void get(const std::string& key, std::string& out) {
    const YAML::Node n = child(key);
    if (!n)
      return;
    if (!n.IsScalar())
      fail(n, key, "expected a string, found " + show(n));
    out = n.Scalar();
  }

  void get(const std::string& key, std::string& out, const std::vector<std::string>& allowed) {
    get(key, out);
    if (std::find(allowed.begin(), allowed.end(), out) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed)
        list += (list.empty() ? "" : ", ") + a;
      fail(child(key), key, "'" + out + "' is not one of " + list);
    }
  }

  template <typename Number> void get(const std::string& key, Number& out, double lo, double hi) {
    const YAML::Node n = child(key);
    if (!n)
      return;
    double v = 0;
    try {
      if (!n.IsScalar())
        throw YAML::Exception(n.Mark(), "");
      if constexpr (std::is_integral_v<Number>) {
        const long long i = n.as<long long>();
        v = double(i);
      } else {
        v = n.as<double>();
      }
    } catch (const YAML::Exception&) {
      fail(n, key,
           std::string("expected ") + (std::is_integral_v<Number> ? "an integer" : "a number") +
               ", found " + show(n));
    }
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream m;
      m << n.Scalar() << " is out of range [" << lo << ", " << hi << "]";
      fail(n, key, m.str());
    }
    out = Number(v);
  }

  // Every key present was read.
  void finish() const {
    if (!node_ || !node_.IsMap())
      return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.Scalar();
      if (!known_.count(k)) {
        std::string list;
        for (const auto& a : known_)
          list += (list.empty() ? "" : ", ") + a;
        throw ConfigError(where(file_, kv.first.Mark()) + ": " + key_path(k) +
                          ": unknown key (known here: " + list + ")");
      }
    }
  }

  const YAML::Node& node() const { return node_; }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }

private:
  YAML::Node node_;
  std::string path_;
  const std::string& file_;
  std::set<std::string> known_;
};

constexpr double kBig = 1e9;

void read_kalman(Section s, KalmanParams& k) {
  s.get("q_accel", k.q_accel, 1e-6, 100);
  s.get("q_size", k.q_size, 1e-6, 100);
  s.get("r_pos", k.r_pos, 1e-6, 100);
  s.get("r_size", k.r_size, 1e-6, 100);
  s.get("init_vel", k.init_vel, 1e-6, 100);
  s.get("velocity_damping", k.velocity_damping, 1e-3, 1);
  s.finish();
}

void read_motion(Section s, CameraMotionParams& m) {
  s.get("work_width", m.work_width, 32, 4096);
  s.get("use_features", m.use_features);
  s.get("use_flow", m.use_flow);
  s.get("orb_features", m.orb_features, 8, 100000);
  s.get("orb_levels", m.orb_levels, 1, 8);
  s.get("match_ratio", m.match_ratio, 0.01, 1);
  s.get("flow_corners", m.flow_corners, 8, 100000);
  s.get("flow_levels", m.flow_levels, 1, 8);
  s.get("corner_level", m.corner_level, 0, 3);
  s.get("ransac_threshold", m.ransac_threshold, 0.01, 100);
  s.get("lo_ransac", m.lo_ransac);
  s.get("refit_rounds", m.refit_rounds, 0, 10);
  s.get("min_correspondences", m.min_correspondences, 4, 100000);
  s.get("max_outlier_ratio", m.max_outlier_ratio, 0, 1);
  s.get("box_margin", m.box_margin, 0, 5);
  s.get("static_ratio", m.static_ratio, 0, 1);
  s.get("features_on_demand", m.features_on_demand);
  s.get("exact_area", m.exact_area);
  s.finish();
}

void read_tracker(Section s, TrackerParams& t) {
  std::string variant = "full";
  s.get("variant", variant, {"baseline", "asr", "md", "md+asr", "mp", "md+mp", "mp+asr", "full"});
  t = TrackerParams::variant(variant, t);
  s.get("decouple", t.decouple);
  s.get("predict", t.predict);
  s.get("adaptive_region", t.adaptive_region);
  s.get("reference_interval", t.reference_interval, 1, 10000);
  s.get("theta_d", t.theta_d, 0, 1);
  s.get("theta_v", t.region.theta_v, 0, 10000);
  s.get("region_sigmas", t.region_sigmas, 0, 100);
  s.get("min_window_scale", t.min_window_scale, 0, 10);
  s.get("max_crop_growth", t.max_crop_growth, 1, 8);
  s.get("mix_static", t.mix_static);
  s.get("mix_memory", t.mix_memory, 1e-3, 1);
  s.get("mix_power", t.mix_power, 0, 16);
  s.get("predict_scale", t.predict_scale);
  s.get("scale_alpha", t.scale_alpha, 0, 1);
  s.get("scale_beta", t.scale_beta, 0, 1);
  s.get("max_growth", t.max_growth, 0, 2);
  s.get("predict_size", t.predict_size);
  s.get("avoid_other_targets", t.avoid_other_targets);
  s.get("second_search", t.second_search);
  s.get("second_search_gap", t.second_search_gap, 0, 100);
  s.get("second_search_overlap", t.second_search_overlap, 0, 1);
  s.get("predict_min_shift", t.predict_min_shift, 0, 100);
  s.get("lost_and_found", t.lost_and_found);
  s.get("lost_crop_growth", t.lost_crop_growth, 1, 4);
  s.get("lost_scan_after", t.lost_scan_after, 0, kBig);
  s.get("lost_scan_tiles", t.lost_scan_tiles, 0, 64);
  s.get("reacquire_score", t.reacquire_score, 0, 1);
  s.get("output_posterior", t.output_posterior);
  s.get("lost_after", t.lost_after, 0, kBig);
  s.get("merge_overlap", t.merge_overlap, 0, 1);
  s.get("merge_after", t.merge_after, 0, kBig);
  read_kalman(s.section("kalman"), t.kalman);
  read_motion(s.section("camera_motion"), t.motion);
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
    parent.fail(n, key, "expected [x, y, w, h], found " + show(n));
  double v[4];
  for (int i = 0; i < 4; ++i) {
    try {
      v[i] = n[i].as<double>();
    } catch (const YAML::Exception&) {
      parent.fail(n[i], key, "expected a number, found " + show(n[i]));
    }
    if (!std::isfinite(v[i]))
      parent.fail(n[i], key, show(n[i]) + " is not a finite number");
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

StreamParams read_stream(Section s, const fs::path& base) {
  StreamParams p;
  const YAML::Node id = s.child("id");
  if (!id)
    s.fail(s.node(), "missing the required key 'id'");
  s.get("id", p.id);
  if (p.id.empty())
    s.fail(id, "id", "must not be empty");
  if (const std::string why = net::text_problem(p.id, net::kMaxStreamIdLength); !why.empty())
    s.fail(id, "id", why);
  const YAML::Node uri = s.child("uri");
  if (!uri)
    s.fail(s.node(), "missing the required key 'uri' (a path, rtsp://..., /dev/videoN or "
                     "synthetic)");
  s.get("uri", p.source.uri);
  if (p.source.uri.empty())
    s.fail(uri, "uri", "must not be empty (a path, rtsp://..., /dev/videoN or synthetic)");
  if (const std::string why = net::text_problem(p.source.uri, net::kMaxUriLength); !why.empty())
    s.fail(uri, "uri", why);
  if (const auto sep = p.source.uri.find("://"); sep != std::string::npos) {
    // Only RTSP comes over a network; anything else would be read as a
    // mangled local path and fail at run time, not here.
    const std::string scheme = p.source.uri.substr(0, sep);
    if (scheme != "rtsp" && scheme != "rtsps")
      s.fail(uri, "uri",
             "scheme '" + scheme.substr(0, 16) +
                 "' is not supported (rtsp://, a path, /dev/videoN or synthetic)");
  }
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
  // Relative paths are relative to the config file.
  const std::string& u = p.source.uri;
  const bool path_like = u != "synthetic" && u.rfind("rtsp://", 0) != 0 &&
                         u.rfind("rtsps://", 0) != 0 && u.rfind("/dev/", 0) != 0;
  if (path_like && fs::path(u).is_relative() &&
      (p.source.kind == SourceKind::Auto || p.source.kind == SourceKind::File ||
       p.source.kind == SourceKind::Folder))
    p.source.uri = (base / u).lexically_normal().string();

  {
    Section r = s.section("reconnect");
    r.get("initial_s", p.reconnect.initial_s, 0.01, 3600);
    r.get("max_s", p.reconnect.max_s, 0.01, 3600);
    r.get("factor", p.reconnect.factor, 1, 10);
    r.get("jitter", p.reconnect.jitter, 0, 1);
    r.get("max_attempts", p.reconnect.max_attempts, 0, kBig);
    r.finish();
    if (p.reconnect.max_s < p.reconnect.initial_s)
      r.fail(r.child("max_s"), "max_s", "must be >= initial_s");
  }
  bool track_scene_targets = synthetic && !s.child("targets");
  {
    Section y = s.section("synthetic");
    auto& sp = p.source.synthetic;
    y.get("width", sp.width, 64, 8192);
    y.get("height", sp.height, 64, 8192);
    y.get("targets", sp.targets, 0, 64);
    y.get("frames", sp.frames, 1, kBig);
    y.get("seed", sp.seed, 0, 4294967295.0);
    y.get("shake_px", sp.shake_px, 0, 1000);
    y.get("pan_px", sp.pan_px, 0, 1000);
    y.get("target_speed", sp.target_speed, 0, 1000);
    y.get("track_targets", track_scene_targets);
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
        const auto& sp = p.source.synthetic;
        if (!clipped_to_frame(it.box, sp.width, sp.height))
          t.fail(box, "box",
                 "is not inside the " + std::to_string(sp.width) + "x" + std::to_string(sp.height) +
                     " frame of the synthetic scene");
      }
      t.get("label", it.label);
      if (const std::string why = net::text_problem(it.label, net::kMaxLabelLength); !why.empty())
        t.fail(t.child("label"), "label", why);
      t.finish();
      p.targets.push_back(it);
    }
  }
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

} // namespace

ServerConfig parse_config(const std::string& text, const std::string& name) {
  const YAML::Node root = read_yaml(text, name);
  ServerConfig c;
  c.file = name;
  Section top(root, "", c.file);
  {
    Section s = top.section("server");
    s.get("log_interval_s", c.log_interval_s, 0, 3600);
    s.get("exit_when_done", c.exit_when_done);
    s.get("name", c.name);
    if (const std::string why = net::text_problem(c.name, net::kMaxServerNameLength); !why.empty())
      s.fail(s.child("name"), "name", why);
    s.get("state_file", c.state_file);
    const fs::path config_path(name);
    if (c.state_file.empty())
      c.state_file = (config_path.parent_path() / config_path.stem()).string() + ".streams.yaml";
    else if (fs::path(c.state_file).is_relative())
      c.state_file = (config_path.parent_path() / c.state_file).string();
    s.finish();
  }
  {
    Section s = top.section("metrics");
    s.get("enabled", c.metrics.enabled);
    s.get("address", c.metrics.address);
    // civetweb binds something else when given an address that does not
    // parse, so it is checked here: a dotted IPv4 address.
    if (in_addr a{}; inet_pton(AF_INET, c.metrics.address.c_str(), &a) != 1)
      s.fail(s.child("address"), "address",
             "'" + c.metrics.address.substr(0, 64) + "' is not an IPv4 address (e.g. 127.0.0.1)");
    s.get("port", c.metrics.port, 0, 65535);
    s.finish();
  }
  {
    Section s = top.section("dds");
    s.get("enabled", c.dds.enabled);
    s.get("config", c.dds.config);
    s.get("reliable_tracks", c.dds.qos.reliable_tracks);
    s.get("track_history", c.dds.qos.track_history, 1, 10000);
    s.get("deadline_s", c.dds.qos.deadline_s, 0.01, 3600);
    s.get("liveliness_s", c.dds.qos.liveliness_s, 0.01, 3600);
    s.get("status_interval_s", c.dds.status_interval_s, 0.05, 3600);
    s.get("wait_for_readers_s", c.dds.wait_for_readers_s, 0, 3600);
    s.get("domain", c.dds.domain, 0, 232); // the DDS spec's range with the default port mapping
    {
      Section ps = s.section("preview");
      auto& pv = c.dds.preview;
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
      auto& sec = c.dds.security;
      ss.get("dir", sec.dir);
      ss.get("identity", sec.identity);
      if (!sec.dir.empty()) {
        namespace fs = std::filesystem;
        if (fs::path(sec.dir).is_relative())
          sec.dir = (fs::path(name).parent_path() / sec.dir).string();
        if (const std::string why = net::security_problem(sec); !why.empty())
          ss.fail(ss.child("dir"), "dir", why);
      }
      ss.finish();
    }
    s.finish();
    if (!c.dds.config.empty() && c.dds.config.find('<') == std::string::npos &&
        std::filesystem::path(c.dds.config).is_relative())
      c.dds.config = (std::filesystem::path(name).parent_path() / c.dds.config).string();
  }
  {
    Section s = top.section("pipeline");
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
  read_detector(top.section("detector"), c);
  read_tracker(top.section("tracker"), c.tracker);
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
  top.finish();
  return c;
}

StreamParams parse_stream_entry(const std::string& text, const std::string& name,
                                const std::string& base_dir) {
  const YAML::Node root = read_yaml(text, name);
  if (!root || !root.IsMap())
    throw ConfigError(name + ": expected a stream entry (a map with id and uri), found " +
                      show(root));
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
