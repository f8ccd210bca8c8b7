// What the live pipeline's stages share: the packet a frame travels in, a
// stream's state (split by the stage that owns each part), and the
// pipeline-wide queues and doorbells. Internal to pipeline/live/: the
// stages and live_pipeline.cpp include it, nothing else does.
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <concurrentqueue/blockingconcurrentqueue.h>
#include <concurrentqueue/concurrentqueue.h>

#include "pipeline/live/fault_log.h"
#include "pipeline/live/latency_histogram.h"
#include "pipeline/live/live_pipeline.h"
#include "pipeline/live/spsc_ring.h"
#include "pipeline/live/stream_capture.h"
#include "pipeline/motion/stream_motion.h"
#include "pipeline/track/stream_tracker.h"

namespace motiontrack::live {

// One frame of one stream on its way through the stages. Owned by exactly
// one stage at a time (it moves through the rings as a unique_ptr); while
// its targets are being detected it stays owned by its stream's in_flight
// and the workers write only their own detection slot.
struct FramePacket {
  CapturedFrame frame;
  int64_t index = 0; // processed frames of the stream before this one
  double time = 0;   // in nominal frame intervals, for the motion model
  std::vector<Box> exclude;
  Correspondences corr;
  MotionEstimate motion;
  std::vector<int> ids;
  std::vector<SearchRequest> requests;
  std::vector<Detection> detections;
  // Automatic targets: whether the object detector looks at this frame,
  // and what of the stream's classes it found (the worker of the frame's
  // object job writes it).
  bool find_objects = false;
  std::vector<ScoredBox> objects;
  std::atomic<int> pending{0}; // detection jobs not finished
  std::atomic<int> faulted{0}; // detection jobs that threw
  int64_t detect_start_ns = 0;
};
using PacketPtr = std::unique_ptr<FramePacket>;

// A runtime API call, applied by the update stage between two frames.
struct Command {
  enum class Kind { Add, Remove } kind = Kind::Add;
  Box box;
  std::string label;
  int id = 0;
  std::shared_ptr<std::promise<AddTargetResult>> reply;
};
void reply(Command& c, bool ok, int id, const std::string& error);

int64_t elapsed_since(int64_t start_ns);

// One stream. Each part says which stage owns it; the atomics at the end
// are how one stage tells another that its part of frame k is complete.
struct LiveStream {
  LiveStream(const StreamParams& p, int i, const LivePipelineParams& lp, const TrackerParams& tp,
             std::shared_ptr<Detector> template_detector);

  // Set at construction, read by everyone.
  const StreamParams params;
  const int index;
  const SourceKind kind;
  const bool live;     // frames arrive on their own clock
  const bool use_slot; // live with DropPolicy::Newest: the LatestSlot, not the ring
  std::unique_ptr<StreamCapture> capture;

  // capture → flow: the newest frame (live) or a ring (recorded).
  LatestSlot<FramePacket> slot;
  SpscRing<PacketPtr> captured;
  Doorbell room_for_capture;  // rung by the flow stage when it takes from `captured`
  SpscRing<PacketPtr> flowed; // flow → homography
  SpscRing<PacketPtr> fitted; // homography → prediction

  // Flow and homography stages (one thread at a time: flow(k) waits for
  // fit(k−1)); the update stage records each frame's boxes into it
  // (StreamMotion's contract: record(k) before exclusion(k+2)).
  StreamMotion motion;
  int64_t next_index = 0; // flow stage only
  double nominal_fps = 25;

  // Prediction and update stages (one thread at a time: `busy`).
  std::unique_ptr<StreamTracker> tracker;
  PacketPtr in_flight;
  // What each target is called: its label, and for automatic targets the
  // class and score (copied into every TrackRecord of it).
  struct Tag {
    std::string label, object_class;
    float class_score = 0;
  };
  std::map<int, Tag> tags;
  int faulty_frames = 0; // in a row: every detection of the frame threw
  // Automatic targets (when params.auto_targets.enabled): the rules'
  // state, the classes kept (ids of the object detector's), their names
  // for labels, and a round asked for at once because a track was lost.
  std::unique_ptr<AutoTargets> auto_targets;
  std::vector<int> object_classes;
  std::vector<std::string> object_class_names;
  bool find_objects_next = false;

  // Progress, published with release by the stage that made it and read
  // with acquire by the stage that waits on it.
  std::atomic<int64_t> fitted_upto{-1}, updated_upto{-1};
  std::atomic<bool> busy{false}; // a frame is between prediction and update
  std::atomic<bool> flow_done{false}, fit_done{false}, predict_done{false}, update_done{false};
  // Set by the publish stage once every frame of the stream is published.
  std::atomic<bool> publish_done{false};
  // remove_stream(): the capture is stopped, the stream drains, and the
  // publish stage takes it out of the list once publish_done (the reply
  // is sent then). Written under PipelineContext::list_mu.
  std::atomic<bool> remove_requested{false};
  std::shared_ptr<std::promise<AddTargetResult>> removal_reply;
  bool retired = false; // publish stage only

  moodycamel::ConcurrentQueue<Command> commands; // any API thread → update stage
  std::atomic<int> target_count{0};              // tracked + adds not yet applied
  std::atomic<int> frame_w{0}, frame_h{0};

  std::atomic<uint64_t> n_captured{0}, n_processed{0}, n_dropped{0}, n_skipped{0};
  std::atomic<int64_t> read_cpu_ns{0}, convert_cpu_ns{0}; // the capture thread's, summed
  std::atomic<int64_t> detect_cpu_ns{0};                  // the workers' on its targets
  std::array<LatencyHistogram, kStageCount> stage_time;
  LatencyHistogram capture_to_publish;

  mutable std::mutex status_mu; // the non-counter part of the status; not on the hot path
  StreamState state = StreamState::Connecting;
  bool failed_by_faults = false; // then Failed stays, whatever the capture reports after
  std::string last_error;
  std::vector<TrackRecord> last_tracks;
  std::vector<int64_t> recent_publish_ns; // publish stage: for measured fps
  double measured_fps = 0;
  double nominal_fps_for_status = 0;
};

// The streams, as one immutable list: a stage thread takes the current
// list once per scan (a shared_ptr copy under a lock held for just that)
// and may use every stream in it for as long as it holds the list, even
// after the stream is removed from the next one. Adding or removing a
// stream publishes a new list; a removed stream is freed when the last
// list holding it goes. (Not std::atomic<std::shared_ptr>: GCC 12's is
// a lock too, one ThreadSanitizer cannot see, and the frames' hand-offs,
// not this copy, are the hot path.)
using StreamList = std::vector<std::shared_ptr<LiveStream>>;

// The pipeline-wide hand-offs: who produces and who consumes each.
struct PipelineContext {
  LivePipelineParams params;
  TrackerParams tracker_params;
  std::mutex list_mu; // serialises the writers of the list (add, remove, start, stop)
  std::shared_ptr<const StreamList> streams() const {
    std::lock_guard lock(current_mu_);
    return current_;
  }
  void set_streams(std::shared_ptr<const StreamList> next) {
    std::lock_guard lock(current_mu_);
    current_.swap(next); // the old list is released outside the lock, below
  }
  std::vector<std::shared_ptr<TrackSink>> sinks;
  FaultLog faults; // sinks, detector calls and masks that threw
  // Each sink told by `call(sink)`: one that throws is recorded as a fault
  // and must not keep the others from being told.
  template <typename Call> void tell_sinks(const Call& call) {
    for (auto& sink : sinks) {
      try {
        call(*sink);
      } catch (const std::exception& e) {
        faults.record("sink " + sink->name(), e.what());
      } catch (...) {
        faults.record("sink " + sink->name(), "an exception that is not a std::exception");
      }
    }
  }
  // Marks a stream failed and stops its capture (the update stage calls it
  // when its faults never stop); the stream drains and ends alone.
  std::function<void(LiveStream&, const std::string& why)> fail_stream;
  // Takes a stream asked to be removed out of the list once all of it is
  // published, tells the sinks and answers the removal (publish stage).
  std::function<void(LiveStream&)> retire_stream;

  struct Job {
    LiveStream* stream = nullptr; // nullptr: the worker exits
    FramePacket* packet = nullptr;
    int slot = 0; // the target's detection slot, or kFindObjects
  };
  static constexpr int kFindObjects = -1; // the frame's object detection
  // The object detector's class names, once a stream with automatic targets
  // has made the pipeline load it (under list_mu); empty before.
  std::vector<std::string> object_class_names;
  bool objects_wanted = false; // a configured stream has automatic targets (workers load early)
  moodycamel::BlockingConcurrentQueue<Job> jobs;          // prediction → workers
  moodycamel::ConcurrentQueue<LiveStream*> detected;      // workers → update (frame complete)
  SpscRing<std::unique_ptr<FrameTracks>> to_publish{256}; // update → publish (all streams)
  Doorbell flow_bell, fit_bell, predict_bell, update_bell, publish_bell;

  std::atomic<int> total_targets{0};
  std::atomic<bool> stopping{false}, publish_finished{false};

private:
  mutable std::mutex current_mu_; // only for the copy of current_
  std::shared_ptr<const StreamList> current_ = std::make_shared<const StreamList>();
};

// The stream with that id in the list, or nullptr.
LiveStream* find_stream(const StreamList& list, const std::string& id);

// The loop of a stage thread that serves every stream: scans them for
// work, sleeps on the stage's doorbell when a whole scan found none, and
// returns once the pipeline is stopping and every stream is done for the
// stage (until then a stream may still be added).
template <typename Stage> void serve_streams(PipelineContext& ctx, Doorbell& bell, Stage& stage) {
  for (;;) {
    const uint32_t seen = bell.epoch();
    const bool stopping = ctx.stopping.load(std::memory_order_acquire);
    bool worked = false, all_done = true;
    const auto list = ctx.streams();
    for (auto& s : *list) {
      while (stage.process(*s))
        worked = true;
      all_done = all_done && stage.done(*s);
    }
    if (all_done && stopping)
      return;
    if (!worked)
      bell.wait(seen);
  }
}

} // namespace motiontrack::live
