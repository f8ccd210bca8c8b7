#include "pipeline/live/stages/capture_handover.h"

namespace motiontrack::live {

void CaptureHandover::deliver(LiveStream& s, CapturedFrame&& f) {
  s.n_captured.fetch_add(1, std::memory_order_relaxed);
  s.stage_time[int(Stage::Decode)].record_ns(f.decode_ns);
  s.read_cpu_ns.fetch_add(f.read_cpu_ns, std::memory_order_relaxed);
  s.convert_cpu_ns.fetch_add(f.convert_cpu_ns, std::memory_order_relaxed);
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
      if (ctx_.stopping.load(std::memory_order_relaxed))
        return;
      if (!s.captured.has_room())
        s.room_for_capture.wait(seen);
    }
  }
  ctx_.flow_bell.ring();
}

} // namespace motiontrack::live
