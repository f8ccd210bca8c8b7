// The live stage pipeline: many streams, many targets per stream, every
// stage running concurrently with the others.
//
//   decode ──► optical flow ──► homography ──► prediction ──► detection ──► update ──► publish
//   (a thread     (one thread for all streams, each)          (worker pool,  (one      (one
//    per stream)                                               one net each)  thread)   thread)
//
// Between two stages, per stream, a bounded SpscRing (one producer stage
// thread, one consumer stage thread, frames in order). A live source's
// capture thread never blocks: it puts each frame in a LatestSlot and the
// flow stage takes the newest when it has room, so stale frames are dropped
// before any costly stage (each drop counted) and the motion model sees the
// true time gap. A recorded source waits instead when its ring is full.
// Detection jobs (one per target) go to the workers through a moodycamel
// ConcurrentQueue (any stream to any worker: multi-consumer), and finished
// frames come back through another (whichever worker finishes last:
// multi-producer).
//
// Data dependencies, per stream, for processed frame k:
// - flow(k) waits for fit(k−1) (LK starts from the last H, and the
//   reference may have been handed over) and for update(k−2), whose boxes
//   it masks out of the background. Flow and homography of k therefore
//   overlap detection of k−1, and the result does not depend on timing.
// - prediction(k) waits for update(k−1): one frame per stream is between
//   prediction and update at a time.
// Frames are never copied between stages: the packet moves, and cv::Mat
// shares its buffer.
//
// The runtime API (add/remove/list targets, status) may be called from any
// thread; commands are applied by the update stage between two frames.
//
// Each stage is a unit of its own, with its threading contract at its top:
// flow_stage, homography_stage, prediction_stage, detection_worker,
// update_stage, publish_stage (what they share: live_stream.h). What a
// frame goes through is StreamTracker's and StreamMotion's, the same code
// the evaluator runs; this class only decides when and on which thread
// each step runs, and wires the stages, the capture threads and the API.
#pragma once

#include <atomic>
#include <future>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/detect/detector.h"
#include "pipeline/live/fault_log.h"
#include "pipeline/live/latency_histogram.h"
#include "pipeline/live/live_types.h"
#include "pipeline/track/stream_tracker.h"

namespace motiontrack {

// Objects: one run of the object detector on a whole frame (automatic
// targets), inside the detection stage's time.
enum class Stage { Decode, Flow, Homography, Prediction, Detection, Update, Publish, Objects };
constexpr int kStageCount = 8;
const char* to_string(Stage s);

// Per stream, for the metrics endpoint and the periodic log line.
struct StreamMetrics {
  StreamStatus status;
  std::array<const LatencyHistogram*, kStageCount> stage{}; // time spent in each stage
  const LatencyHistogram* capture_to_publish = nullptr;
  std::array<size_t, 4> queue_depth{}; // capture, flow→homography, homography→prediction, publish
  std::shared_ptr<const void> keep;    // the stream the pointers above point into
};

struct AddTargetResult {
  bool ok = false;
  int id = 0;
  std::string error;
};

class LivePipeline {
public:
  // Loads one detector per worker (throws naming the model file when it
  // cannot) and checks the streams (ids unique, limits); starts nothing.
  LivePipeline(const LivePipelineParams& params, const TrackerParams& tracker,
               const DetectorParams& detector, const std::vector<StreamParams>& streams);
  ~LivePipeline();

  LivePipeline(const LivePipeline&) = delete;
  LivePipeline& operator=(const LivePipeline&) = delete;

  // Before start().
  void add_sink(std::shared_ptr<TrackSink> sink);
  // Where contained faults are reported (default: stderr), rate-limited.
  void set_fault_reporter(FaultLog::Reporter reporter);
  // Faults contained so far (sinks, detector calls, masks), by where.
  std::map<std::string, uint64_t> faults() const;

  void start();
  // Stops the sources, lets every frame already read go through to the
  // sinks, publishes the final stream states and joins every thread.
  void stop();
  // True once every stream listed has ended or failed and all its frames
  // are published (recorded sources); waits up to timeout_s. The stages
  // keep running until stop(): a stream may still be added.
  bool wait_until_done(double timeout_s);
  bool done() const;

  // The runtime API. add_target checks what it can at once (stream known,
  // box finite and inside the frame, limits) and refuses with a message
  // naming the problem; the target itself starts on the next frame, and
  // the future resolves with its id then.
  std::future<AddTargetResult> add_target(const std::string& stream, const Box& box,
                                          const std::string& label = {});
  std::future<AddTargetResult> remove_target(const std::string& stream, int id);
  // The stream's targets as of its last updated frame (the one the latest
  // add or remove reply was sent on, so a caller reads its own writes);
  // false when the stream is unknown.
  bool list_targets(const std::string& stream, std::vector<TrackRecord>& out) const;

  // After start() (from any thread).
  std::vector<StreamStatus> status() const;
  std::vector<StreamMetrics> metrics() const;
  int workers() const;
  std::vector<std::string> stream_ids() const;

  // Cameras at runtime. add_stream checks the entry as the constructor
  // checks a configured one (id unique, max_streams, the target limits;
  // the same messages) and starts it at once; "" when it is added.
  // remove_stream stops the stream's source; its frames already read go
  // through, its final state is published, the sinks get
  // on_stream_removed, and then the future resolves (the id is free again).
  std::string add_stream(const StreamParams& stream);
  std::future<AddTargetResult> remove_stream(const std::string& stream);

  struct Impl;

private:
  std::unique_ptr<Impl> impl_;
};

} // namespace motiontrack
