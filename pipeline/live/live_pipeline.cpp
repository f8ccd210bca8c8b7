#include "pipeline/live/live_pipeline.h"

#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>

#include "pipeline/live/detection_worker.h"
#include "pipeline/live/flow_stage.h"
#include "pipeline/live/homography_stage.h"
#include "pipeline/live/live_stream.h"
#include "pipeline/live/prediction_stage.h"
#include "pipeline/live/publish_stage.h"
#include "pipeline/live/update_stage.h"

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

namespace live {

void reply(Command& c, bool ok, int id, const std::string& error) {
  if (c.reply)
    c.reply->set_value(AddTargetResult{ok, id, error});
}

int64_t elapsed_since(int64_t start_ns) {
  return steady_now_ns() - start_ns;
}

LiveStream::LiveStream(const StreamParams& p, int i, const LivePipelineParams& lp,
                       const TrackerParams& tp, std::shared_ptr<Detector> template_detector)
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

size_t PipelineContext::index_of(const std::string& id) const {
  for (size_t i = 0; i < streams.size(); ++i)
    if (streams[i]->params.id == id)
      return i;
  return streams.size();
}

} // namespace live

using live::Command;
using live::FramePacket;
using live::LiveStream;
using live::PacketPtr;

// The wiring: the stages, their threads, the capture threads and the
// runtime API. What each stage does is in its own unit.
struct LivePipeline::Impl : live::PipelineContext {
  std::vector<std::unique_ptr<Detector>> worker_detectors; // one per worker, that worker's only
  std::vector<live::DetectionWorker> workers;
  live::FlowStage flow{*this};
  live::HomographyStage homography{*this};
  live::PredictionStage prediction{*this};
  live::UpdateStage update{*this};
  live::PublishStage publish{*this};
  std::vector<std::thread> threads;
  bool started = false, stopped = false;

  // ---- status ----
  void set_state(LiveStream& s, StreamState st, const std::string& error) {
    {
      std::lock_guard lock(s.status_mu);
      if (s.failed_by_faults && st != StreamState::Failed)
        return; // the capture's own ending after fail_stream() changes nothing
      s.state = st;
      if (!error.empty())
        s.last_error = error;
    }
    const StreamStatus status = status_of(s);
    for (auto& sink : sinks) {
      try {
        sink->on_status(status);
      } catch (const std::exception& e) {
        faults.record("sink " + sink->name(), e.what());
      } catch (...) {
        faults.record("sink " + sink->name(), "an exception that is not a std::exception");
      }
    }
  }

  StreamStatus status_of(const LiveStream& s) const {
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

  // A stream whose faults never stop: failed and stopped, alone. Called on
  // the update thread; the capture thread is joined by stop() as usual.
  void fail(LiveStream& s, const std::string& why) {
    faults.record("stream failed", "stream '" + s.params.id + "': " + why);
    {
      std::lock_guard lock(s.status_mu);
      s.failed_by_faults = true; // first: a capture ending now cannot overwrite Failed
    }
    set_state(s, StreamState::Failed, why);
    s.capture->request_stop();
    s.room_for_capture.ring(); // a recorded capture may wait for room
  }

  // ---- decode (capture threads) ----
  void deliver(LiveStream& s, CapturedFrame&& f) {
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
};

LivePipeline::LivePipeline(const LivePipelineParams& params, const TrackerParams& tracker,
                           const DetectorParams& detector, const std::vector<StreamParams>& streams)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.params = params;
  m.tracker_params = tracker;
  m.fail_stream = [&m](LiveStream& s, const std::string& why) { m.fail(s, why); };
  const auto make_detector = [&](const DetectorParams& d) {
    return params.detector_factory ? params.detector_factory(d) : Detector::create(d);
  };
  if (params.queue_capacity < 1 || params.capture_queue < 1)
    throw std::invalid_argument("queue sizes must be at least 1");
  if (int(streams.size()) > params.max_streams)
    throw std::invalid_argument(std::to_string(streams.size()) + " streams configured, limit " +
                                std::to_string(params.max_streams));
  const int workers =
      params.workers > 0 ? params.workers : int(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 0; i < workers; ++i) {
    m.worker_detectors.push_back(make_detector(detector));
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
  std::shared_ptr<Detector> template_detector = make_detector(detector);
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
        std::make_unique<LiveStream>(sp, int(m.streams.size()), params, tracker, template_detector);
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

void LivePipeline::set_fault_reporter(FaultLog::Reporter reporter) {
  impl_->faults.set_reporter(std::move(reporter));
}

std::map<std::string, uint64_t> LivePipeline::faults() const {
  return impl_->faults.counts();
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
    LiveStream& s = *sp;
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
    m.workers.emplace_back(m, *d);
  for (auto& w : m.workers)
    m.threads.emplace_back([&w] { w.run(); });
  m.threads.emplace_back([&m] { live::serve_streams(m, m.flow_bell, m.flow); });
  m.threads.emplace_back([&m] { live::serve_streams(m, m.fit_bell, m.homography); });
  m.threads.emplace_back([&m] { live::serve_streams(m, m.predict_bell, m.prediction); });
  m.threads.emplace_back([&m] { m.update.run(); });
  m.threads.emplace_back([&m] { m.publish.run(); });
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
    m.jobs.enqueue(live::PipelineContext::Job{});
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
  LiveStream& s = *m.streams[i];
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
  const LiveStream& s = *impl_->streams[i];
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
    const LiveStream& s = *sp;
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
