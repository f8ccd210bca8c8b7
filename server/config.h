// The server's configuration: one YAML file mapped onto the params structs
// of the pipeline one to one, so every default is written once (in the
// structs) and configs/default.yaml documents them.
//
// load_config() refuses a bad file at start: an unknown key, a wrong type,
// an out-of-range value or a missing required key throws ConfigError with
// the file, line, column and key path named, e.g.
//   configs/x.yaml:12:14: tracker.theta_d: 1.5 is out of range [0, 1]
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "net/net_types.h"
#include "pipeline/common/yaml_section.h"
#include "pipeline/detect/detector.h"
#include "pipeline/live/live_types.h"
#include "pipeline/track/stream_tracker.h"

namespace motiontrack {

struct MetricsConfig {
  bool enabled = true;
  std::string address = "127.0.0.1"; // loopback unless told otherwise
  int port = 9464;                   // 0: any free port (logged)
};

// The Preview topic (net/preview.h): JPEGs of each stream for viewers,
// encoded only while a reader is matched to that stream's topic.
struct PreviewConfig {
  bool enabled = true;
  int max_width = 640; // downscaled to fit, aspect kept; never upscaled
  int max_height = 480;
  int quality = 70; // JPEG quality, 1..100
  double fps = 10;  // at most this many pictures per second per stream
};

struct DdsConfig {
  bool enabled = true;
  int domain = 0;     // DDS domain id
  std::string config; // Cyclone DDS XML; "": CYCLONEDDS_URI, else configs/cyclonedds-loopback.xml
  net::QosParams qos;
  double status_interval_s = 1; // status republished this often (counters, fps)
  // Before starting, wait up to this long for a FrameTracks reader, so that
  // a client started first gets every frame of a recorded file (a sample
  // written before the match is lost); 0: start at once.
  double wait_for_readers_s = 0;
  PreviewConfig preview;
  net::DdsSecurity security{"", "server"}; // off unless dir is given
};

struct ServerConfig {
  std::string file; // where it was read from
  LivePipelineParams pipeline;
  TrackerParams tracker;
  std::string detector_kind = "auto"; // auto: NanoTrack v2 when its models are found, else NCC
  DetectorParams detector;            // kind and model_dir resolved by resolve_detector()
  std::vector<StreamParams> streams;
  MetricsConfig metrics;
  DdsConfig dds;
  double log_interval_s = 5;  // the periodic status line; 0: off
  bool exit_when_done = true; // exit once every stream has ended (recorded sources)
  // This server's name on the domain: add-stream commands name the server
  // meant, and every reply says which answered. "": the host name.
  std::string name;
  // The cameras added and removed at runtime, kept across a restart; "":
  // next to the config (my.yaml: my.streams.yaml).
  std::string state_file;
  int opencv_threads = 1; // OpenCV's own threads; the pipeline is the parallelism
};

ServerConfig load_config(const std::string& path);
ServerConfig parse_config(const std::string& yaml_text, const std::string& name);

// One entry of a config's `streams` list from YAML text (an add-stream
// command's spec, an entry of the state file): the keys, defaults, bounds
// and messages a config's entry has, with `name` where a config names its
// file; relative paths are relative to base_dir. The pipeline limits
// (max_streams, targets) are the pipeline's to check.
StreamParams parse_stream_entry(const std::string& yaml_text, const std::string& name,
                                const std::string& base_dir);

// Fills detector.kind and detector.model_dir from detector_kind and the
// models folder (option, MOTIONTRACK_MODELS, ../shared), and the object
// detector's folder; returns a line saying what was chosen and why. Throws
// ConfigError when a NanoTrack kind is asked for and its models are not
// found, or when a stream's automatic targets ask for a class the object
// detector does not have (named by file, line and key).
std::string resolve_detector(ServerConfig& config);

} // namespace motiontrack
