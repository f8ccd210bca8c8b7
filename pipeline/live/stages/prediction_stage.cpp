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
  s.stage_time[int(Stage::Prediction)].record_ns(elapsed_since(t0));
  const int n = int(p->ids.size());
  p->pending.store(n, std::memory_order_relaxed);
  p->detect_start_ns = steady_now_ns();
  FramePacket* raw = p.get();
  s.in_flight = std::move(p);
  s.busy.store(true, std::memory_order_relaxed); // only this thread reads it as false→true
  if (n == 0) {
    ctx_.detected.enqueue(&s);
    ctx_.update_bell.ring();
  } else {
    for (int i = 0; i < n; ++i)
      ctx_.jobs.enqueue(PipelineContext::Job{&s, raw, i});
  }
  return true;
}

} // namespace motiontrack::live
