// What the live pipeline is told (stream and pipeline parameters) and what
// it tells its sinks (the tracks of each frame, each stream's status).
// Plain data: the DDS layer, the log and the metrics endpoint all read
// these, and none of them is known to the pipeline.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/common/geometry.h"
#include "pipeline/detect/detector.h"
#include "pipeline/detect/object_detector.h"
#include "pipeline/live/sources/frame_source.h"
#include "pipeline/mask/mask_segmenter.h"
#include "pipeline/motion/camera_motion.h"
#include "pipeline/track/auto_targets.h"
#include "pipeline/track/stream_tracker.h"

namespace motiontrack {

// Reconnection after a live source is lost: delays grow from initial_s by
// `factor` up to max_s, each scaled by a random factor in [1 − jitter, 1 +
// jitter] so that many cameras lost together do not retry in lockstep.
struct ReconnectParams {
  double initial_s = 0.5;
  double max_s = 10;
  double factor = 2;
  double jitter = 0.3;
  int max_attempts = 0; // 0: for ever; otherwise the stream fails after this many
};

struct InitialTarget {
  Box box;
  std::string label;
  int id = 0; // 0: the next id; > 0: kept (a standby taking over keeps the primary's)
};

// Targets the object detector starts on a stream by itself: every
// `every_frames` frames (and on the frame after a track is lost) the
// detector looks at the whole frame; a detection of one of `classes` that
// no track covers starts one, labelled with its class, where the zones
// allow (pipeline/track/auto_targets.h has the rules).
struct AutoTargetConfig {
  bool enabled = false;
  std::vector<std::string> classes{"person"}; // names of the object detector's classes
  int every_frames = 5;
  AutoTargetParams rules;
  // Where `classes` was read ("file:line:column: streams[0].auto_targets.classes"),
  // for the refusal of a class the detector does not know; "": not from a file.
  std::string classes_from;
};

struct StreamParams {
  std::string id;
  SourceParams source;
  ReconnectParams reconnect;
  std::vector<InitialTarget> targets; // added on the stream's first frame
  // Per-target masks: the detector's own, or segmented inside the box
  // (pipeline/mask/mask_segmenter.h, by mask_method), computed by the detection
  // workers.
  bool masks = false;
  MaskMethod mask_method = MaskMethod::Colour;
  AutoTargetConfig auto_targets;
  // The server's, not the pipeline's: this server is the stream's standby
  // (server/standby.h); it opens the camera only when the primary is lost.
  bool standby = false;
};

// What a live source's frames do when the pipeline is behind. Newest: only
// the newest frame waits (a frame not yet taken is replaced and counted as
// dropped): the lowest latency. Queue: up to capture_queue frames wait, in
// order; when that is full the frame just read is dropped: every frame is
// processed through short bursts, at the cost of latency.
enum class DropPolicy { Newest, Queue };

struct LivePipelineParams {
  int workers = 0;        // detection workers, one network each; 0: one per core
  int queue_capacity = 2; // frames between two stages, per stream
  int capture_queue = 8;  // frames read ahead (recorded: backpressure past it)
  DropPolicy drop_policy = DropPolicy::Newest; // live sources
  int max_streams = 16;
  int max_targets_per_stream = 32;
  int max_targets = 256; // over all streams
  // A stream whose every detection has failed (thrown) on this many frames
  // in a row is marked failed and stopped alone; the others go on. 0: never.
  // Below TrackerParams::lost_after (50), or the tracks are gone first.
  int fail_after_faulty_frames = 25;
  // Makes each worker's and the template detector (empty: Detector::create).
  // A seam for tests that need a detector that fails on purpose.
  std::function<std::unique_ptr<Detector>(const DetectorParams&)> detector_factory;
  // The object detector of the streams with automatic targets (one per
  // worker, made when the first such stream needs it); model_dir "": the
  // models folder's yolox-nano (MOTIONTRACK_MODELS, the repository's).
  ObjectDetectorParams object_detector;
  // Makes each worker's object detector (empty: ObjectDetector::create):
  // the same seam, for tests that decide what is found.
  std::function<std::unique_ptr<ObjectDetector>(const ObjectDetectorParams&)>
      object_detector_factory;
};

enum class StreamState { Connecting, Live, Reconnecting, Ended, Failed };
const char* to_string(StreamState s);

struct StreamStatus {
  std::string id;
  std::string uri;
  SourceKind kind = SourceKind::Auto;
  cv::Size size;
  double fps = 0;          // nominal (the source's)
  double measured_fps = 0; // frames published per second, recently
  bool live = false;
  StreamState state = StreamState::Connecting;
  uint64_t captured = 0, processed = 0, dropped = 0, skipped = 0, reconnects = 0;
  // CPU seconds its capture has spent reading frames (demux, decode and the
  // conversion to BGR) and converting alone, since the stream started.
  double read_cpu_s = 0, convert_cpu_s = 0;
  double detect_cpu_s = 0; // the detection workers' CPU seconds on its targets (and masks)
  int targets = 0;
  std::string last_error;
};

struct TrackRecord {
  int id = 0;
  std::string label;
  // Automatic targets: the object detector's class (its name) and the score
  // of the detection that last confirmed the track; "" and 0 for a target
  // given by hand.
  std::string object_class;
  float class_score = 0;
  TargetResult result; // box, confidence, state, prediction, search, velocity
  cv::Mat mask;        // CV_8U over mask_rect(result.box), 255 on the target; empty: none
};

// Why a track ended: "lost" (the tracker lost it), "removed" (a command),
// "left the frame" or "not seen" (automatic targets).
struct EndedTrack {
  int id = 0;
  std::string reason;
};

struct FrameTracks {
  std::string stream_id;
  int64_t sequence = 0;   // frame number within the source
  int64_t index = 0;      // frames processed by the stream so far (0-based)
  int64_t capture_ns = 0; // steady clock
  int64_t publish_ns = 0; // steady clock, as handed to the sinks
  double media_s = 0;
  cv::Size frame_size;
  MotionEstimate motion;
  std::vector<TrackRecord> tracks;
  std::vector<EndedTrack> ended; // the tracks that ended with this frame, and why
  cv::Mat frame;                 // the frame itself (shared, not copied), for previews and overlays
};

// Receives every processed frame's tracks, in order per stream, on the
// publish stage's thread; and status changes from any thread. Must not
// block: a sink that needs time queues the work for itself.
class TrackSink {
public:
  virtual ~TrackSink() = default;
  // Names the sink in fault reports and /metrics ("sink dds").
  virtual std::string name() const { return "sink"; }
  virtual void on_frame(const FrameTracks& frame) = 0;
  virtual void on_status(const StreamStatus&) {}
  // A stream removed at runtime, once its last frame and status are out:
  // nothing more comes for this id (unless a stream of that id is added).
  virtual void on_stream_removed(const std::string& /*stream_id*/) {}
};

} // namespace motiontrack
