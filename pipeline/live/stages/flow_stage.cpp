#include "pipeline/live/stages/flow_stage.h"

namespace motiontrack::live {

bool FlowStage::process(LiveStream& s) {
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
      ctx_.fit_bell.ring();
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
  ctx_.fit_bell.ring();
  return true;
}

} // namespace motiontrack::live
