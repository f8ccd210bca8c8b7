#include "pipeline/live/stages/prediction_stage.h"

namespace motiontrack::live {

bool PredictionStage::process(LiveStream& s) {
  if (s.predict_done.load(std::memory_order_relaxed) ||
      s.busy.load(std::memory_order_acquire)) // acquire: the update of k−1 is complete
    return false;
  const bool upstream_done = s.fit_done.load(std::memory_order_acquire);
  auto q = s.fitted.try_pop();
  if (!q) {
    if (upstream_done) {
      s.predict_done.store(true, std::memory_order_release);
      ctx_.update_bell.ring();
    }
    return false;
  }
  ctx_.fit_bell.ring(); // room in `fitted`
  PacketPtr p = std::move(*q);
  const int64_t t0 = steady_now_ns();
  StreamTracker& tr = *s.tracker;
  tr.begin_frame(p->frame.bgr, p->time, p->motion);
  for (auto& [id, req] : tr.plan_frame()) {
    p->ids.push_back(id);
    p->requests.push_back(std::move(req));
  }
  p->detections.resize(p->ids.size());
  const AutoTargetConfig& at = s.params.auto_targets;
  // Streams look on different frames (their index staggers the phase), so
  // that many cameras' whole-frame detections do not all fall due at once.
  p->find_objects = at.enabled && ((p->index + s.index) % at.every_frames == 0 ||
                                   s.find_objects_next || p->index == 0);
  s.find_objects_next = false;
  s.stage_time[int(Stage::Prediction)].record_ns(elapsed_since(t0));
  const int n = int(p->ids.size());
  const int jobs = n + (p->find_objects ? 1 : 0);
  p->pending.store(jobs, std::memory_order_relaxed);
  p->detect_start_ns = steady_now_ns();
  FramePacket* raw = p.get();
  s.in_flight = std::move(p);
  s.busy.store(true, std::memory_order_relaxed); // only this thread reads it as false→true
  if (jobs == 0) {
    ctx_.detected.enqueue(&s);
    ctx_.update_bell.ring();
    return true;
  }
  // The whole frame's detection first: it is the longest, and the targets'
  // jobs go to the other workers meanwhile.
  if (raw->find_objects)
    ctx_.jobs.enqueue(PipelineContext::Job{&s, raw, PipelineContext::kFindObjects});
  for (int i = 0; i < n; ++i)
    ctx_.jobs.enqueue(PipelineContext::Job{&s, raw, i});
  return true;
}

} // namespace motiontrack::live
