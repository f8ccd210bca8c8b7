#include "pipeline/live/publish_stage.h"

namespace motiontrack::live {

void PublishStage::publish(FrameTracks& f) {
  LiveStream& s = *ctx_.streams[ctx_.index_of(f.stream_id)];
  const int64_t t0 = steady_now_ns();
  f.publish_ns = t0;
  for (auto& sink : ctx_.sinks) {
    // One sink that throws must not keep the frame from the others.
    try {
      sink->on_frame(f);
    } catch (const std::exception& e) {
      ctx_.faults.record("sink " + sink->name(), e.what());
    } catch (...) {
      ctx_.faults.record("sink " + sink->name(), "an exception that is not a std::exception");
    }
  }
  s.capture_to_publish.record_ns(f.publish_ns - f.capture_ns);
  s.n_processed.fetch_add(1, std::memory_order_relaxed);
  auto& recent = s.recent_publish_ns;
  recent.push_back(f.publish_ns);
  while (recent.size() > 2 && recent.back() - recent.front() > 2'000'000'000)
    recent.erase(recent.begin());
  std::lock_guard lock(s.status_mu);
  if (recent.size() >= 2)
    s.measured_fps = double(recent.size() - 1) * 1e9 / double(recent.back() - recent.front());
  s.stage_time[int(Stage::Publish)].record_ns(elapsed_since(t0));
}

void PublishStage::run() {
  for (;;) {
    const uint32_t seen = ctx_.publish_bell.epoch();
    bool all_done = true;
    for (auto& st : ctx_.streams)
      all_done = all_done && st->update_done.load(std::memory_order_acquire);
    bool worked = false;
    while (auto f = ctx_.to_publish.try_pop()) {
      publish(**f);
      worked = true;
    }
    if (all_done && !worked && !ctx_.to_publish.has_data()) {
      ctx_.publish_finished.store(true, std::memory_order_release);
      return;
    }
    if (!worked)
      ctx_.publish_bell.wait(seen);
  }
}

} // namespace motiontrack::live
