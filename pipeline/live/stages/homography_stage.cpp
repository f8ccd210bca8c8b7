#include "pipeline/live/stages/homography_stage.h"

namespace motiontrack::live {

bool HomographyStage::process(LiveStream& s) {
  if (s.fit_done.load(std::memory_order_relaxed) || !s.fitted.has_room())
    return false;
  const bool upstream_done = s.flow_done.load(std::memory_order_acquire);
  auto q = s.flowed.try_pop();
  if (!q) {
    if (upstream_done) {
      s.fit_done.store(true, std::memory_order_release);
      ctx_.predict_bell.ring();
    }
    return false;
  }
  PacketPtr p = std::move(*q);
  const int64_t t0 = steady_now_ns();
  p->motion = s.motion.fit(p->corr, p->exclude);
  s.stage_time[int(Stage::Homography)].record_ns(elapsed_since(t0));
  // release: flow(k+1) reads the camera motion this thread just changed.
  s.fitted_upto.store(p->index, std::memory_order_release);
  s.fitted.try_push(p);
  ctx_.flow_bell.ring();
  ctx_.predict_bell.ring();
  return true;
}

} // namespace motiontrack::live
