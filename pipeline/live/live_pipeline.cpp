#include "pipeline/live/live_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>

#include "pipeline/common/data_paths.h"
#include "pipeline/live/live_stream.h"
#include "pipeline/live/stages/capture_handover.h"
#include "pipeline/live/stages/detection_worker.h"
#include "pipeline/live/stages/flow_stage.h"
#include "pipeline/live/stages/homography_stage.h"
#include "pipeline/live/stages/prediction_stage.h"
#include "pipeline/live/stages/publish_stage.h"
#include "pipeline/live/stages/update_stage.h"
#include "pipeline/live/target_places.h"

namespace motiontrack {

const char* to_string(Stage s) {
  static const char* names[] = {"decode",    "flow",   "homography", "prediction",
                                "detection", "update", "publish",    "objects"};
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

LiveStream* find_stream(const StreamList& list, const std::string& id) {
  for (const auto& s : list)
    if (s->params.id == id)
      return s.get();
  return nullptr;
}

} // namespace live

using live::Command;
using live::find_stream;
using live::FramePacket;
using live::LiveStream;
using live::PacketPtr;
using live::StreamList;

// The wiring: the stages, their threads, the capture threads and the
// runtime API. What each stage does is in its own unit.
struct LivePipeline::Impl : live::PipelineContext {
  std::vector<std::unique_ptr<Detector>> worker_detectors; // one per worker, that worker's only
  std::vector<live::DetectionWorker> workers;
  live::CaptureHandover handover{*this};
  live::FlowStage flow{*this};
  live::HomographyStage homography{*this};
  live::PredictionStage prediction{*this};
  live::UpdateStage update{*this};
  live::PublishStage publish{*this};
  std::shared_ptr<Detector> template_detector; // shared by the streams' trackers (update stage)
  std::vector<std::thread> threads;
  bool started = false, stopped = false; // under list_mu
  int next_index = 0;                    // LiveStream::index, under list_mu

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
    tell_sinks([&](TrackSink& sink) { sink.on_status(status); });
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
    st.read_cpu_s = 1e-9 * double(s.read_cpu_ns.load(std::memory_order_relaxed));
    st.convert_cpu_s = 1e-9 * double(s.convert_cpu_ns.load(std::memory_order_relaxed));
    st.detect_cpu_s = 1e-9 * double(s.detect_cpu_ns.load(std::memory_order_relaxed));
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

  // ---- the stream list ----
  // What a new stream must satisfy against the ones listed (the config's
  // streams at construction, add_stream later): the same rules, the same
  // messages.
  std::string refusal_for(const StreamParams& sp, const StreamList& list) const {
    if (sp.id.empty())
      return "a stream has an empty id";
    if (const LiveStream* s = find_stream(list, sp.id))
      return "stream id '" + sp.id + "' is used twice" +
             (s->remove_requested.load() ? " (that stream is being removed)" : "");
    if (int(list.size()) >= params.max_streams)
      return std::to_string(list.size() + 1) + " streams, limit " +
             std::to_string(params.max_streams);
    if (int(sp.targets.size()) > params.max_targets_per_stream)
      return "stream '" + sp.id + "' has " + std::to_string(sp.targets.size()) +
             " targets, limit " + std::to_string(params.max_targets_per_stream);
    return {};
  }

  // ---- automatic targets ----
  // The object detector's classes, loaded once (a detector made and let go:
  // the workers make their own), for checking and labelling the streams'
  // classes; "" when loaded, else why it cannot be. Under list_mu.
  std::string load_object_classes() {
    if (!object_class_names.empty())
      return {};
    try {
      const auto d = params.object_detector_factory
                         ? params.object_detector_factory(params.object_detector)
                         : ObjectDetector::create(params.object_detector);
      object_class_names = d->class_names();
    } catch (const std::exception& e) {
      return std::string("the object detector cannot be loaded: ") + e.what();
    }
    if (object_class_names.empty())
      return "the object detector has no classes";
    return {};
  }

  // Why a stream's automatic targets cannot run ("" when they can): the
  // detector must load and know every class asked for.
  std::string auto_target_refusal(const StreamParams& sp) {
    const AutoTargetConfig& at = sp.auto_targets;
    if (!at.enabled)
      return {};
    const std::string where = "stream '" + sp.id + "': auto_targets: ";
    if (const std::string why = load_object_classes(); !why.empty())
      return where + why;
    if (at.classes.empty())
      return where + "classes: none given";
    if (at.every_frames < 1)
      return where + "every_frames: must be at least 1";
    if (const std::string why = unknown_class(object_class_names, at.classes); !why.empty())
      return (at.classes_from.empty() ? where + "classes" : at.classes_from) + ": " + why;
    return {};
  }

  // After auto_target_refusal said "".
  void set_up_auto_targets(LiveStream& s) {
    const AutoTargetConfig& at = s.params.auto_targets;
    if (!at.enabled)
      return;
    s.auto_targets = std::make_unique<AutoTargets>(at.rules);
    s.object_class_names = object_class_names;
    for (const std::string& c : at.classes)
      s.object_classes.push_back(
          int(std::find(object_class_names.begin(), object_class_names.end(), c) -
              object_class_names.begin()));
  }

  std::shared_ptr<LiveStream> make_stream(const StreamParams& sp) {
    auto s =
        std::make_shared<LiveStream>(sp, next_index++, params, tracker_params, template_detector);
    s->target_count.store(int(sp.targets.size()));
    set_up_auto_targets(*s);
    return s;
  }

  void make_capture(LiveStream& s) {
    s.capture = std::make_unique<StreamCapture>(
        s.params, [this, &s](CapturedFrame&& f) { handover.deliver(s, std::move(f)); },
        [this, &s](StreamState st, const std::string& err) {
          set_state(s, st, err);
          flow_bell.ring(); // a finished capture lets the flow stage drain the stream
        },
        [&s](const std::string& err) {
          s.n_skipped.fetch_add(1, std::memory_order_relaxed);
          std::lock_guard lock(s.status_mu);
          s.last_error = err;
        });
  }

  void publish_list(StreamList next) {
    set_streams(std::make_shared<const StreamList>(std::move(next)));
  }

  // On the publish thread, once every frame of a removed stream is out: the
  // stream leaves the list (it is freed when the last stage's list of it
  // goes), its targets leave the server's count, the sinks are told.
  void retire(LiveStream& s) {
    s.capture->join(); // finished: the flow stage saw it end before anything drained
    std::shared_ptr<std::promise<AddTargetResult>> reply;
    {
      std::lock_guard lock(list_mu);
      StreamList next;
      const auto current = streams(); // held: a temporary would go before the loop runs
      for (const auto& x : *current)
        if (x.get() != &s)
          next.push_back(x);
      publish_list(std::move(next));
      reply = std::move(s.removal_reply);
    }
    total_targets.fetch_sub(s.target_count.load(), std::memory_order_relaxed);
    tell_sinks([&](TrackSink& sink) { sink.on_stream_removed(s.params.id); });
    if (reply)
      reply->set_value(AddTargetResult{true, 0, {}});
  }

  void ring_every_bell() {
    flow_bell.ring();
    fit_bell.ring();
    predict_bell.ring();
    update_bell.ring();
    publish_bell.ring();
  }
};

LivePipeline::LivePipeline(const LivePipelineParams& params, const TrackerParams& tracker,
                           const DetectorParams& detector, const std::vector<StreamParams>& streams)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.params = params;
  if (m.params.object_detector.model_dir.empty())
    m.params.object_detector.model_dir =
        (std::filesystem::path(resolve_models_dir()) / "yolox-nano").string();
  m.tracker_params = tracker;
  m.fail_stream = [&m](LiveStream& s, const std::string& why) { m.fail(s, why); };
  m.retire_stream = [&m](LiveStream& s) { m.retire(s); };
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
    live::DetectionWorker::open(*m.worker_detectors.back());
  }
  m.template_detector = make_detector(detector);
  StreamList list;
  int total = 0;
  for (const auto& sp : streams) {
    if (const std::string why = m.refusal_for(sp, list); !why.empty())
      throw std::invalid_argument(why);
    if (const std::string why = m.auto_target_refusal(sp); !why.empty())
      throw std::invalid_argument(why);
    m.objects_wanted = m.objects_wanted || sp.auto_targets.enabled;
    total += int(sp.targets.size());
    list.push_back(m.make_stream(sp));
  }
  if (total > params.max_targets)
    throw std::invalid_argument(std::to_string(total) + " targets configured, limit " +
                                std::to_string(params.max_targets));
  m.total_targets.store(total);
  m.publish_list(std::move(list));
}

LivePipeline::~LivePipeline() {
  stop();
}

void LivePipeline::add_sink(std::shared_ptr<TrackSink> sink) {
  std::lock_guard lock(impl_->list_mu);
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
  std::lock_guard lock(m.list_mu); // no stream is added half-way through
  if (m.started)
    return;
  m.started = true;
  const auto list = m.streams();
  for (auto& s : *list)
    m.make_capture(*s);
  for (auto& d : m.worker_detectors)
    m.workers.emplace_back(m, *d);
  for (auto& w : m.workers)
    m.threads.emplace_back([&w] { w.run(); });
  m.threads.emplace_back([&m] { live::serve_streams(m, m.flow_bell, m.flow); });
  m.threads.emplace_back([&m] { live::serve_streams(m, m.fit_bell, m.homography); });
  m.threads.emplace_back([&m] { live::serve_streams(m, m.predict_bell, m.prediction); });
  m.threads.emplace_back([&m] { m.update.run(); });
  m.threads.emplace_back([&m] { m.publish.run(); });
  for (auto& s : *list)
    s->capture->start();
}

bool LivePipeline::done() const {
  if (impl_->publish_finished.load(std::memory_order_acquire))
    return true;
  const auto list = impl_->streams();
  for (const auto& s : *list)
    if (!s->publish_done.load(std::memory_order_acquire))
      return false;
  return !list->empty() || impl_->stopping.load();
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
  std::shared_ptr<const live::StreamList> list;
  {
    std::lock_guard lock(m.list_mu); // no stream added after this
    if (!m.started || m.stopped)
      return;
    m.stopped = true;
    m.stopping.store(true);
    list = m.streams();
  }
  // Streams retired meanwhile were joined when they were; the rest now.
  for (auto& s : *list)
    s->capture->request_stop();
  for (auto& s : *list) {
    s->room_for_capture.ring();
    s->capture->join();
  }
  m.ring_every_bell();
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
  const auto list = m.streams(); // keeps the stream while it is used here
  LiveStream* found = live::find_stream(*list, stream);
  if (!found)
    return refuse("unknown stream '" + stream + "'");
  LiveStream& s = *found;
  if (!std::isfinite(box.x) || !std::isfinite(box.y) || !std::isfinite(box.w) ||
      !std::isfinite(box.h))
    return refuse("box has a non-finite coordinate");
  if (!(box.w > 0 && box.h > 0))
    return refuse("box must have w > 0 and h > 0");
  const int W = s.frame_w.load(std::memory_order_relaxed),
            H = s.frame_h.load(std::memory_order_relaxed);
  if (W == 0)
    return refuse("stream '" + stream + "' has no frame yet");
  const std::optional<Box> clipped = clipped_to_frame(box, W, H);
  if (!clipped)
    return refuse(frame_refusal(box, W, H));
  if (s.update_done.load(std::memory_order_acquire))
    return refuse("stream '" + stream + "' has ended");
  live::TargetPlaces::Full full{};
  std::optional<live::TargetPlaces> place =
      live::TargetPlaces::claim(s.target_count, m.params.max_targets_per_stream, m.total_targets,
                                m.params.max_targets, 1, full);
  if (!place)
    return refuse(full == live::TargetPlaces::Full::Stream
                      ? "stream '" + stream + "' already has " +
                            std::to_string(m.params.max_targets_per_stream) + " targets (the limit)"
                      : "the server already has " + std::to_string(m.params.max_targets) +
                            " targets (the limit)");
  Command c;
  c.kind = Command::Kind::Add;
  c.box = *clipped;
  c.label = label;
  c.reply = std::make_shared<std::promise<AddTargetResult>>();
  auto f = c.reply->get_future();
  s.commands.enqueue(std::move(c));
  place->keep(); // the update stage gives it back if the target does not start
  m.update_bell.ring();
  return f;
}

std::future<AddTargetResult> LivePipeline::remove_target(const std::string& stream, int id) {
  Impl& m = *impl_;
  const auto list = m.streams();
  LiveStream* s = live::find_stream(*list, stream);
  if (!s || s->update_done.load(std::memory_order_acquire)) {
    std::promise<AddTargetResult> now;
    now.set_value(AddTargetResult{
        false, id, !s ? "unknown stream '" + stream + "'" : "stream '" + stream + "' has ended"});
    return now.get_future();
  }
  Command c;
  c.kind = Command::Kind::Remove;
  c.id = id;
  c.reply = std::make_shared<std::promise<AddTargetResult>>();
  auto f = c.reply->get_future();
  s->commands.enqueue(std::move(c));
  m.update_bell.ring();
  return f;
}

bool LivePipeline::list_targets(const std::string& stream, std::vector<TrackRecord>& out) const {
  const auto list = impl_->streams();
  const LiveStream* s = live::find_stream(*list, stream);
  if (!s)
    return false;
  std::lock_guard lock(s->status_mu);
  out = s->last_tracks;
  return true;
}

std::vector<std::string> LivePipeline::stream_ids() const {
  std::vector<std::string> ids;
  const auto list = impl_->streams(); // held for the loop (see status())
  for (const auto& s : *list)
    ids.push_back(s->params.id);
  return ids;
}

std::string LivePipeline::add_stream(const StreamParams& params) {
  Impl& m = *impl_;
  std::shared_ptr<LiveStream> s;
  {
    std::lock_guard lock(m.list_mu);
    if (m.stopped)
      return "the server is stopping";
    const auto list = m.streams();
    if (std::string why = m.refusal_for(params, *list); !why.empty())
      return why;
    if (std::string why = m.auto_target_refusal(params); !why.empty())
      return why;
    const int n = int(params.targets.size());
    if (m.total_targets.fetch_add(n) + n > m.params.max_targets) {
      m.total_targets.fetch_sub(n);
      return "the server already has " + std::to_string(m.total_targets.load()) + " targets; " +
             std::to_string(n) + " more would pass the limit of " +
             std::to_string(m.params.max_targets);
    }
    s = m.make_stream(params);
    if (m.started)
      m.make_capture(*s); // before the stream is listed: a stage never sees it without one
    StreamList next = *list;
    next.push_back(s);
    m.publish_list(std::move(next));
    if (m.started)
      s->capture->start();
  }
  m.ring_every_bell();
  return {};
}

std::future<AddTargetResult> LivePipeline::remove_stream(const std::string& stream) {
  Impl& m = *impl_;
  std::promise<AddTargetResult> now;
  std::lock_guard lock(m.list_mu);
  const auto list = m.streams();
  LiveStream* s = live::find_stream(*list, stream);
  const char* why = !s                           ? "unknown stream '"
                    : m.stopped || !m.started    ? "the server is not running: stream '"
                    : s->remove_requested.load() ? "already being removed: stream '"
                                                 : nullptr;
  if (why) {
    now.set_value(AddTargetResult{false, 0, why + stream + "'"});
    return now.get_future();
  }
  s->removal_reply = std::make_shared<std::promise<AddTargetResult>>();
  auto f = s->removal_reply->get_future();
  s->remove_requested.store(true, std::memory_order_release);
  // The stream ends as any stopped source does: the frames read go through,
  // its final state is published, then the publish stage retires it.
  s->capture->request_stop();
  s->room_for_capture.ring();
  m.ring_every_bell();
  return f;
}

std::vector<StreamStatus> LivePipeline::status() const {
  std::vector<StreamStatus> out;
  // The list held for the loop: `*impl_->streams()` in the range would free
  // the shared_ptr before the first iteration (a stream removed meanwhile
  // then freed the vector under the loop; TSan caught it).
  const auto list = impl_->streams();
  for (const auto& s : *list)
    out.push_back(impl_->status_of(*s));
  return out;
}

std::vector<StreamMetrics> LivePipeline::metrics() const {
  std::vector<StreamMetrics> out;
  const auto list = impl_->streams(); // held for the loop (see status())
  for (const auto& sp : *list) {
    const LiveStream& s = *sp;
    StreamMetrics m;
    m.keep = sp; // the histograms below are the stream's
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
