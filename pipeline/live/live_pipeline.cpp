#include "pipeline/live/live_pipeline.h"

#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>

#include <concurrentqueue/blockingconcurrentqueue.h>
#include <concurrentqueue/concurrentqueue.h>

#include "pipeline/live/spsc_ring.h"
#include "pipeline/mask_segmenter.h"
#include "pipeline/live/stream_capture.h"

namespace motiontrack {

const char* to_string(Stage s) {
  static const char* names[] = {"decode",    "flow",   "homography", "prediction",
                                "detection", "update", "publish"};
  return names[int(s)];
}

const char* to_string(StreamState s) {
  switch (s) {
  case StreamState::Connecting:
    return "connecting";
  case StreamState::Live:
    return "live";
  case StreamState::Reconnecting:
    return "reconnecting";
  case StreamState::Ended:
    return "ended";
  case StreamState::Failed:
    return "failed";
  }
  return "?";
}

namespace {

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
  std::atomic<int> pending{0}; // detection jobs not finished
  int64_t detect_start_ns = 0;
};
using PacketPtr = std::unique_ptr<FramePacket>;

struct Command {
  enum class Kind { Add, Remove } kind = Kind::Add;
  Box box;
  std::string label;
  int id = 0;
  std::shared_ptr<std::promise<AddTargetResult>> reply;
};

int64_t elapsed_since(int64_t start_ns) {
  return steady_now_ns() - start_ns;
}

} // namespace

struct Stream {
  Stream(const StreamParams& p, int i, const LivePipelineParams& lp, const TrackerParams& tp,
         std::shared_ptr<Detector> template_detector)
      : params(p), index(i), kind(resolve_kind(p.source)),
        live(kind == SourceKind::Rtsp || kind == SourceKind::V4l2 || p.source.realtime),
        use_slot(live && lp.drop_policy == DropPolicy::Newest), captured(size_t(lp.capture_queue)),
        flowed(size_t(lp.queue_capacity)), fitted(size_t(lp.queue_capacity)),
        motion(tp.motion, tp.decouple, tp.reference_interval),
        tracker(std::make_unique<StreamTracker>(tp, std::move(template_detector),
                                                StreamTracker::Motion::External)) {
    std::vector<Box> initial;
    for (const auto& t : p.targets)
      initial.push_back(t.box);
    motion.set_initial_targets(std::move(initial));
  }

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
  std::map<int, std::string> labels;

  // Progress, published with release by the stage that made it and read
  // with acquire by the stage that waits on it.
  std::atomic<int64_t> fitted_upto{-1}, updated_upto{-1};
  std::atomic<bool> busy{false}; // a frame is between prediction and update
  std::atomic<bool> flow_done{false}, fit_done{false}, predict_done{false}, update_done{false};

  moodycamel::ConcurrentQueue<Command> commands; // any API thread → update stage
  std::atomic<int> target_count{0};              // tracked + adds not yet applied
  std::atomic<int> frame_w{0}, frame_h{0};

  std::atomic<uint64_t> n_captured{0}, n_processed{0}, n_dropped{0}, n_skipped{0};
  std::array<LatencyHistogram, kStageCount> stage_time;
  LatencyHistogram capture_to_publish;

  mutable std::mutex status_mu; // the non-counter part of the status; not on the hot path
  StreamState state = StreamState::Connecting;
  std::string last_error;
  std::vector<TrackRecord> last_tracks;
  std::vector<int64_t> recent_publish_ns; // publish stage: for measured fps
  double measured_fps = 0;
  double nominal_fps_for_status = 0;
};

struct LivePipeline::Impl {
  LivePipelineParams params;
  TrackerParams tracker_params;
  std::vector<std::unique_ptr<Stream>> streams;
  std::vector<std::shared_ptr<TrackSink>> sinks;
  std::vector<std::unique_ptr<Detector>> worker_detectors; // one per worker, that worker's only

  struct Job {
    Stream* stream = nullptr; // nullptr: the worker exits
    FramePacket* packet = nullptr;
    int slot = 0;
  };
  moodycamel::BlockingConcurrentQueue<Job> jobs;          // prediction → workers
  moodycamel::ConcurrentQueue<Stream*> detected;          // workers → update (frame complete)
  SpscRing<std::unique_ptr<FrameTracks>> to_publish{256}; // update → publish (all streams)
  Doorbell flow_bell, fit_bell, predict_bell, update_bell, publish_bell;

  std::atomic<int> total_targets{0};
  std::atomic<bool> stopping{false}, publish_finished{false};
  std::vector<std::thread> threads;
  bool started = false, stopped = false;

  // ---- status ----
  void set_state(Stream& s, StreamState st, const std::string& error) {
    {
      std::lock_guard lock(s.status_mu);
      s.state = st;
      if (!error.empty())
        s.last_error = error;
    }
    const StreamStatus status = status_of(s);
    for (auto& sink : sinks)
      sink->on_status(status);
  }

  StreamStatus status_of(const Stream& s) const {
    StreamStatus st;
    st.id = s.params.id;
    st.uri = s.params.source.uri;
    st.kind = s.kind;
    st.live = s.live;
    st.size = {s.frame_w.load(std::memory_order_relaxed),
               s.frame_h.load(std::memory_order_relaxed)};
    st.captured = s.n_captured.load(std::memory_order_relaxed);
    st.processed = s.n_processed.load(std::memory_order_relaxed);
    st.dropped = s.n_dropped.load(std::memory_order_relaxed);
    st.skipped = s.n_skipped.load(std::memory_order_relaxed);
    st.reconnects = s.capture ? s.capture->reconnects() : 0;
    st.targets = s.target_count.load(std::memory_order_relaxed);
    std::lock_guard lock(s.status_mu);
    st.fps = s.nominal_fps_for_status;
    st.measured_fps = s.measured_fps;
    st.state = s.state;
    st.last_error = s.last_error;
    return st;
  }

  // ---- decode (capture threads) ----
  void deliver(Stream& s, CapturedFrame&& f) {
    s.n_captured.fetch_add(1, std::memory_order_relaxed);
    s.stage_time[int(Stage::Decode)].record_ns(f.decode_ns);
    auto p = std::make_unique<FramePacket>();
    p->frame = std::move(f);
    if (s.use_slot) {
      // Never block a live source: the newest frame replaces an untaken one.
      if (s.slot.put(std::move(p)))
        s.n_dropped.fetch_add(1, std::memory_order_relaxed);
    } else if (s.live) {
      // DropPolicy::Queue: never block either; a full queue drops this frame.
      if (!s.captured.try_push(p)) {
        s.n_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
      }
    } else {
      // Recorded: wait for room (backpressure), so nothing is dropped.
      while (!s.captured.try_push(p)) {
        const uint32_t seen = s.room_for_capture.epoch();
        if (stopping.load(std::memory_order_relaxed))
          return;
        if (!s.captured.has_room())
          s.room_for_capture.wait(seen);
      }
    }
    flow_bell.ring();
  }

  // ---- optical flow ----
  bool try_flow(Stream& s) {
    if (s.flow_done.load(std::memory_order_relaxed) || !s.flowed.has_room())
      return false;
    const int64_t k = s.next_index;
    // flow(k) after fit(k−1) and update(k−2): see the header.
    if (s.fitted_upto.load(std::memory_order_acquire) < k - 1 ||
        s.updated_upto.load(std::memory_order_acquire) < k - 2)
      return false;
    const bool capture_finished = !s.capture || s.capture->finished();
    PacketPtr p;
    if (s.use_slot) {
      p = s.slot.take();
    } else if (auto q = s.captured.try_pop()) {
      p = std::move(*q);
      s.room_for_capture.ring();
    }
    if (!p) {
      if (capture_finished) {
        s.flow_done.store(true, std::memory_order_release);
        fit_bell.ring();
      }
      return false;
    }
    const int64_t t0 = steady_now_ns();
    if (k == 0) {
      const SourceInfo info = s.capture->info();
      s.nominal_fps = info.fps > 0 ? info.fps : 25;
      {
        std::lock_guard lock(s.status_mu);
        s.nominal_fps_for_status = s.nominal_fps;
      }
      s.frame_w.store(p->frame.bgr.cols, std::memory_order_relaxed);
      s.frame_h.store(p->frame.bgr.rows, std::memory_order_relaxed);
    }
    p->index = k;
    p->time = p->frame.media_s * s.nominal_fps;
    p->exclude = s.motion.exclusion(k);
    p->corr = s.motion.correspond(p->frame.bgr, p->exclude);
    ++s.next_index;
    s.stage_time[int(Stage::Flow)].record_ns(elapsed_since(t0));
    s.flowed.try_push(p); // room checked above; this thread is the only producer
    fit_bell.ring();
    return true;
  }

  // ---- homography ----
  bool try_fit(Stream& s) {
    if (s.fit_done.load(std::memory_order_relaxed) || !s.fitted.has_room())
      return false;
    const bool upstream_done = s.flow_done.load(std::memory_order_acquire);
    auto q = s.flowed.try_pop();
    if (!q) {
      if (upstream_done) {
        s.fit_done.store(true, std::memory_order_release);
        predict_bell.ring();
      }
      return false;
    }
    PacketPtr p = std::move(*q);
    const int64_t t0 = steady_now_ns();
    p->motion = s.motion.fit(p->corr, p->exclude);
    s.stage_time[int(Stage::Homography)].record_ns(elapsed_since(t0));
    // release: flow(k+1) reads the CameraMotion this thread just changed.
    s.fitted_upto.store(p->index, std::memory_order_release);
    s.fitted.try_push(p);
    flow_bell.ring();
    predict_bell.ring();
    return true;
  }

  // ---- prediction ----
  bool try_predict(Stream& s) {
    if (s.predict_done.load(std::memory_order_relaxed) ||
        s.busy.load(std::memory_order_acquire)) // acquire: the update of k−1 is complete
      return false;
    const bool upstream_done = s.fit_done.load(std::memory_order_acquire);
    auto q = s.fitted.try_pop();
    if (!q) {
      if (upstream_done) {
        s.predict_done.store(true, std::memory_order_release);
        update_bell.ring();
      }
      return false;
    }
    fit_bell.ring(); // room in `fitted`
    PacketPtr p = std::move(*q);
    const int64_t t0 = steady_now_ns();
    StreamTracker& tr = *s.tracker;
    tr.begin_frame(p->frame.bgr, p->time, p->motion);
    for (auto& [id, req] : tr.plan_frame()) {
      p->ids.push_back(id);
      p->requests.push_back(std::move(req));
    }
    p->detections.resize(p->ids.size());
    s.stage_time[int(Stage::Prediction)].record_ns(elapsed_since(t0));
    const int n = int(p->ids.size());
    p->pending.store(n, std::memory_order_relaxed);
    p->detect_start_ns = steady_now_ns();
    FramePacket* raw = p.get();
    s.in_flight = std::move(p);
    s.busy.store(true, std::memory_order_relaxed); // only this thread reads it as false→true
    if (n == 0) {
      detected.enqueue(&s);
      update_bell.ring();
    } else {
      for (int i = 0; i < n; ++i)
        jobs.enqueue(Job{&s, raw, i});
    }
    return true;
  }

  // ---- detection (workers) ----
  void run_worker(Detector& detector) {
    for (;;) {
      Job job;
      jobs.wait_dequeue(job);
      if (!job.stream)
        return;
      FramePacket& p = *job.packet;
      const StreamTracker& tr = *job.stream->tracker;
      // Read-only use of the tracker: its frame and templates do not change
      // while the frame is in flight (the update stage waits for `pending`).
      Detection& det = p.detections[job.slot];
      det = detector.detect(tr.detector_frame(), tr.target_template(p.ids[job.slot]),
                            p.requests[job.slot]);
      if (job.stream->params.masks && det.mask.empty())
        det.mask = segment_in_box(tr.detector_frame().bgr, det.box);
      // acq_rel: this slot's write is visible to whoever sees the count reach
      // 0, and the last worker sees every other slot.
      if (p.pending.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        detected.enqueue(job.stream);
        update_bell.ring();
      }
    }
  }

  // ---- update ----
  void reply(Command& c, bool ok, int id, const std::string& error) {
    if (c.reply)
      c.reply->set_value(AddTargetResult{ok, id, error});
  }

  void apply_commands(Stream& s, FramePacket& p, std::vector<int>& removed,
                      std::vector<TrackRecord>& added) {
    StreamTracker& tr = *s.tracker;
    const auto add = [&](const Box& box, const std::string& label) {
      const int id = tr.add_target(p.frame.bgr, box, p.time);
      s.labels[id] = label;
      TrackRecord rec;
      rec.id = id;
      rec.label = label;
      rec.result.id = id;
      rec.result.box = rec.result.predicted = box;
      rec.result.confidence = 1;
      added.push_back(rec);
      return id;
    };
    if (p.index == 0)
      for (const auto& t : s.params.targets)
        add(t.box, t.label);
    Command c;
    while (s.commands.try_dequeue(c)) {
      if (c.kind == Command::Kind::Add) {
        reply(c, true, add(c.box, c.label), {});
      } else if (tr.remove_target(c.id)) {
        s.labels.erase(c.id);
        removed.push_back(c.id);
        s.target_count.fetch_sub(1, std::memory_order_relaxed);
        total_targets.fetch_sub(1, std::memory_order_relaxed);
        reply(c, true, c.id, {});
      } else {
        reply(c, false, c.id, "stream '" + s.params.id + "' has no target " + std::to_string(c.id));
      }
    }
  }

  void update(Stream& s) {
    PacketPtr p = std::move(s.in_flight);
    s.stage_time[int(Stage::Detection)].record_ns(elapsed_since(p->detect_start_ns));
    const int64_t t0 = steady_now_ns();
    StreamTracker& tr = *s.tracker;
    auto out = std::make_unique<FrameTracks>();
    out->stream_id = s.params.id;
    out->sequence = p->frame.number;
    out->index = p->index;
    out->capture_ns = p->frame.capture_ns;
    out->media_s = p->frame.media_s;
    out->frame_size = p->frame.bgr.size();
    out->motion = p->motion;
    for (size_t i = 0; i < p->ids.size(); ++i) {
      TrackRecord rec;
      rec.id = p->ids[i];
      rec.label = s.labels[rec.id];
      rec.result = tr.finish(rec.id, p->detections[i]);
      // The mask belongs to the detection: published when the output is it.
      if (rec.result.updated && !tracker_params.output_posterior)
        rec.mask = p->detections[i].mask;
      out->tracks.push_back(std::move(rec));
    }
    // The tracker's lifecycle: tracks lost on this frame are gone now.
    for (const int id : tr.end_frame()) {
      s.labels.erase(id);
      out->removed.push_back(id);
      s.target_count.fetch_sub(1, std::memory_order_relaxed);
      total_targets.fetch_sub(1, std::memory_order_relaxed);
    }
    std::vector<TrackRecord> added;
    apply_commands(s, *p, out->removed, added);
    // What flow(k+2) keeps out of its background: every target as it now stands.
    s.motion.record(p->index, tr.target_boxes());
    for (auto& rec : added)
      out->tracks.push_back(std::move(rec));
    out->frame = std::move(p->frame.bgr);
    s.stage_time[int(Stage::Update)].record_ns(elapsed_since(t0));
    while (!to_publish.try_push(out)) {
      // Full (256 frames): the publish stage is cheap and only ever briefly
      // behind, so a short sleep rather than a doorbell of its own.
      publish_bell.ring();
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    publish_bell.ring();
    // release: the recorded boxes and the tracker's state are complete before
    // flow(k+2) and prediction(k+1) may start.
    s.updated_upto.store(p->index, std::memory_order_release);
    s.busy.store(false, std::memory_order_release);
    flow_bell.ring();
    predict_bell.ring();
  }

  // Commands for streams that will see no more frames are answered now.
  void refuse_commands(Stream& s) {
    Command c;
    while (s.commands.try_dequeue(c)) {
      if (c.kind == Command::Kind::Add) {
        s.target_count.fetch_sub(1, std::memory_order_relaxed);
        total_targets.fetch_sub(1, std::memory_order_relaxed);
      }
      reply(c, false, c.id, "stream '" + s.params.id + "' has ended");
    }
  }

  // ---- publish ----
  void publish(FrameTracks& f) {
    Stream& s = *streams[index_of(f.stream_id)];
    const int64_t t0 = steady_now_ns();
    f.publish_ns = t0;
    for (auto& sink : sinks)
      sink->on_frame(f);
    s.capture_to_publish.record_ns(f.publish_ns - f.capture_ns);
    s.n_processed.fetch_add(1, std::memory_order_relaxed);
    auto& recent = s.recent_publish_ns;
    recent.push_back(f.publish_ns);
    while (recent.size() > 2 && recent.back() - recent.front() > 2'000'000'000)
      recent.erase(recent.begin());
    std::lock_guard lock(s.status_mu);
    if (recent.size() >= 2)
      s.measured_fps = double(recent.size() - 1) * 1e9 / double(recent.back() - recent.front());
    s.last_tracks.clear();
    for (const auto& rec : f.tracks)
      if (std::find(f.removed.begin(), f.removed.end(), rec.id) == f.removed.end())
        s.last_tracks.push_back(rec);
    s.stage_time[int(Stage::Publish)].record_ns(elapsed_since(t0));
  }

  size_t index_of(const std::string& id) const {
    for (size_t i = 0; i < streams.size(); ++i)
      if (streams[i]->params.id == id)
        return i;
    return streams.size();
  }

  // ---- the stage threads ----
  // Scans every stream for work; sleeps on the stage's doorbell when a
  // whole scan found none; returns when every stream is done for the stage.
  template <typename Try, typename Done> void stage_loop(Doorbell& bell, Try try_one, Done done) {
    for (;;) {
      const uint32_t seen = bell.epoch();
      bool worked = false, all_done = true;
      for (auto& s : streams) {
        while (try_one(*s))
          worked = true;
        all_done = all_done && done(*s);
      }
      if (all_done)
        return;
      if (!worked)
        bell.wait(seen);
    }
  }

  void run_update_stage() {
    for (;;) {
      const uint32_t seen = update_bell.epoch();
      bool worked = false;
      Stream* s = nullptr;
      while (detected.try_dequeue(s)) {
        update(*s);
        worked = true;
      }
      bool all_done = true;
      for (auto& st : streams) {
        if (!st->update_done.load(std::memory_order_relaxed) &&
            st->predict_done.load(std::memory_order_acquire) &&
            !st->busy.load(std::memory_order_acquire)) {
          refuse_commands(*st);
          st->update_done.store(true, std::memory_order_release);
          publish_bell.ring();
        }
        all_done = all_done && st->update_done.load(std::memory_order_relaxed);
      }
      if (all_done)
        return;
      if (!worked)
        update_bell.wait(seen);
    }
  }

  void run_publish_stage() {
    for (;;) {
      const uint32_t seen = publish_bell.epoch();
      bool all_done = true;
      for (auto& st : streams)
        all_done = all_done && st->update_done.load(std::memory_order_acquire);
      bool worked = false;
      while (auto f = to_publish.try_pop()) {
        publish(**f);
        worked = true;
      }
      if (all_done && !worked && !to_publish.has_data()) {
        publish_finished.store(true, std::memory_order_release);
        return;
      }
      if (!worked)
        publish_bell.wait(seen);
    }
  }
};

LivePipeline::LivePipeline(const LivePipelineParams& params, const TrackerParams& tracker,
                           const DetectorParams& detector, const std::vector<StreamParams>& streams)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.params = params;
  m.tracker_params = tracker;
  if (params.queue_capacity < 1 || params.capture_queue < 1)
    throw std::invalid_argument("queue sizes must be at least 1");
  if (int(streams.size()) > params.max_streams)
    throw std::invalid_argument(std::to_string(streams.size()) + " streams configured, limit " +
                                std::to_string(params.max_streams));
  const int workers =
      params.workers > 0 ? params.workers : int(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 0; i < workers; ++i) {
    m.worker_detectors.push_back(Detector::create(detector));
    // A network's first inference allocates its layers and is several times
    // slower than the rest: pay for it here, not on a live stream's first
    // frames (which would otherwise be dropped while it runs).
    const DetectorFrame grey = DetectorFrame::from(cv::Mat(240, 320, CV_8UC3, cv::Scalar(128)));
    Detector& d = *m.worker_detectors.back();
    const auto tmpl = d.make_template(grey, Box{140, 100, 40, 40});
    SearchRequest q;
    q.centre = q.window_centre = {160, 120};
    q.prior = {40, 40};
    q.crop_side = d.standard_crop_side(q.prior);
    d.detect(grey, *tmpl, q);
  }
  std::shared_ptr<Detector> template_detector = Detector::create(detector);
  std::set<std::string> seen;
  int total = 0;
  for (const auto& sp : streams) {
    if (sp.id.empty())
      throw std::invalid_argument("a stream has an empty id");
    if (!seen.insert(sp.id).second)
      throw std::invalid_argument("stream id '" + sp.id + "' is used twice");
    if (int(sp.targets.size()) > params.max_targets_per_stream)
      throw std::invalid_argument("stream '" + sp.id + "' has " +
                                  std::to_string(sp.targets.size()) + " targets, limit " +
                                  std::to_string(params.max_targets_per_stream));
    total += int(sp.targets.size());
    auto s =
        std::make_unique<Stream>(sp, int(m.streams.size()), params, tracker, template_detector);
    s->target_count.store(int(sp.targets.size()));
    m.streams.push_back(std::move(s));
    ids_.push_back(sp.id);
  }
  if (total > params.max_targets)
    throw std::invalid_argument(std::to_string(total) + " targets configured, limit " +
                                std::to_string(params.max_targets));
  m.total_targets.store(total);
}

LivePipeline::~LivePipeline() {
  stop();
}

void LivePipeline::add_sink(std::shared_ptr<TrackSink> sink) {
  if (impl_->started)
    throw std::logic_error("add_sink after start");
  impl_->sinks.push_back(std::move(sink));
}

int LivePipeline::workers() const {
  return int(impl_->worker_detectors.size());
}

void LivePipeline::start() {
  Impl& m = *impl_;
  if (m.started)
    return;
  m.started = true;
  for (auto& sp : m.streams) {
    Stream& s = *sp;
    s.capture = std::make_unique<StreamCapture>(
        s.params, [&m, &s](CapturedFrame&& f) { m.deliver(s, std::move(f)); },
        [&m, &s](StreamState st, const std::string& err) {
          m.set_state(s, st, err);
          m.flow_bell.ring(); // a finished capture lets the flow stage drain the stream
        },
        [&s](const std::string& err) {
          s.n_skipped.fetch_add(1, std::memory_order_relaxed);
          std::lock_guard lock(s.status_mu);
          s.last_error = err;
        });
  }
  for (auto& d : m.worker_detectors)
    m.threads.emplace_back([&m, det = d.get()] { m.run_worker(*det); });
  m.threads.emplace_back([&m] {
    m.stage_loop(
        m.flow_bell, [&m](Stream& s) { return m.try_flow(s); },
        [](Stream& s) { return s.flow_done.load(std::memory_order_relaxed); });
  });
  m.threads.emplace_back([&m] {
    m.stage_loop(
        m.fit_bell, [&m](Stream& s) { return m.try_fit(s); },
        [](Stream& s) { return s.fit_done.load(std::memory_order_relaxed); });
  });
  m.threads.emplace_back([&m] {
    m.stage_loop(
        m.predict_bell, [&m](Stream& s) { return m.try_predict(s); },
        [](Stream& s) { return s.predict_done.load(std::memory_order_relaxed); });
  });
  m.threads.emplace_back([&m] { m.run_update_stage(); });
  m.threads.emplace_back([&m] { m.run_publish_stage(); });
  for (auto& s : m.streams)
    s->capture->start();
}

bool LivePipeline::done() const {
  return impl_->publish_finished.load(std::memory_order_acquire);
}

bool LivePipeline::wait_until_done(double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (std::chrono::steady_clock::now() >= until)
      return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

void LivePipeline::stop() {
  Impl& m = *impl_;
  if (!m.started || m.stopped)
    return;
  m.stopped = true;
  m.stopping.store(true);
  for (auto& s : m.streams)
    s->capture->request_stop();
  for (auto& s : m.streams) {
    s->room_for_capture.ring();
    s->capture->join();
  }
  m.flow_bell.ring();
  // The stages drain what was read, then return one after another; the
  // workers are told to exit once the update stage (their only client) has.
  const size_t workers = m.worker_detectors.size();
  for (size_t i = workers; i < m.threads.size(); ++i)
    m.threads[i].join();
  for (size_t i = 0; i < workers; ++i)
    m.jobs.enqueue(Impl::Job{});
  for (size_t i = 0; i < workers; ++i)
    m.threads[i].join();
}

std::future<AddTargetResult> LivePipeline::add_target(const std::string& stream, const Box& box,
                                                      const std::string& label) {
  Impl& m = *impl_;
  std::promise<AddTargetResult> now;
  const auto refuse = [&](const std::string& why) {
    now.set_value(AddTargetResult{false, 0, why});
    return now.get_future();
  };
  const size_t i = m.index_of(stream);
  if (i == m.streams.size())
    return refuse("unknown stream '" + stream + "'");
  Stream& s = *m.streams[i];
  if (!std::isfinite(box.x) || !std::isfinite(box.y) || !std::isfinite(box.w) ||
      !std::isfinite(box.h))
    return refuse("box has a non-finite coordinate");
  if (!(box.w > 0 && box.h > 0))
    return refuse("box must have w > 0 and h > 0");
  const int W = s.frame_w.load(std::memory_order_relaxed),
            H = s.frame_h.load(std::memory_order_relaxed);
  if (W == 0)
    return refuse("stream '" + stream + "' has no frame yet");
  if (box.x < 0 || box.y < 0 || box.x + box.w > W || box.y + box.h > H)
    return refuse("box " + std::to_string(box.x) + "," + std::to_string(box.y) + "," +
                  std::to_string(box.w) + "," + std::to_string(box.h) + " is not inside the " +
                  std::to_string(W) + "x" + std::to_string(H) + " frame");
  if (s.update_done.load(std::memory_order_acquire))
    return refuse("stream '" + stream + "' has ended");
  if (s.target_count.fetch_add(1) >= m.params.max_targets_per_stream) {
    s.target_count.fetch_sub(1);
    return refuse("stream '" + stream + "' already has " +
                  std::to_string(m.params.max_targets_per_stream) + " targets (the limit)");
  }
  if (m.total_targets.fetch_add(1) >= m.params.max_targets) {
    m.total_targets.fetch_sub(1);
    s.target_count.fetch_sub(1);
    return refuse("the server already has " + std::to_string(m.params.max_targets) +
                  " targets (the limit)");
  }
  Command c;
  c.kind = Command::Kind::Add;
  c.box = box;
  c.label = label;
  c.reply = std::make_shared<std::promise<AddTargetResult>>();
  auto f = c.reply->get_future();
  s.commands.enqueue(std::move(c));
  m.update_bell.ring();
  return f;
}

std::future<AddTargetResult> LivePipeline::remove_target(const std::string& stream, int id) {
  Impl& m = *impl_;
  const size_t i = m.index_of(stream);
  if (i == m.streams.size() || m.streams[i]->update_done.load(std::memory_order_acquire)) {
    std::promise<AddTargetResult> now;
    now.set_value(AddTargetResult{false, id,
                                  i == m.streams.size() ? "unknown stream '" + stream + "'"
                                                        : "stream '" + stream + "' has ended"});
    return now.get_future();
  }
  Command c;
  c.kind = Command::Kind::Remove;
  c.id = id;
  c.reply = std::make_shared<std::promise<AddTargetResult>>();
  auto f = c.reply->get_future();
  m.streams[i]->commands.enqueue(std::move(c));
  m.update_bell.ring();
  return f;
}

bool LivePipeline::list_targets(const std::string& stream, std::vector<TrackRecord>& out) const {
  const size_t i = impl_->index_of(stream);
  if (i == impl_->streams.size())
    return false;
  const Stream& s = *impl_->streams[i];
  std::lock_guard lock(s.status_mu);
  out = s.last_tracks;
  return true;
}

std::vector<StreamStatus> LivePipeline::status() const {
  std::vector<StreamStatus> out;
  for (const auto& s : impl_->streams)
    out.push_back(impl_->status_of(*s));
  return out;
}

std::vector<StreamMetrics> LivePipeline::metrics() const {
  std::vector<StreamMetrics> out;
  for (const auto& sp : impl_->streams) {
    const Stream& s = *sp;
    StreamMetrics m;
    m.status = impl_->status_of(s);
    for (int i = 0; i < kStageCount; ++i)
      m.stage[i] = &s.stage_time[i];
    m.capture_to_publish = &s.capture_to_publish;
    m.queue_depth = {s.use_slot ? size_t(s.slot.has_value()) : s.captured.depth(), s.flowed.depth(),
                     s.fitted.depth(), impl_->to_publish.depth()};
    out.push_back(m);
  }
  return out;
}

} // namespace motiontrack
