#include "pipeline/live/stages/publish_stage.h"

namespace motiontrack::live {

void PublishStage::publish(std::shared_ptr<const StreamList>& list, FrameTracks& f) {
  // A stream leaves the list only after all its frames are published, so
  // it is in the newest list; one added since `list` was taken is not in it.
  LiveStream* found = find_stream(*list, f.stream_id);
  if (!found) {
    list = ctx_.streams();
    found = find_stream(*list, f.stream_id);
  }
  LiveStream& s = *found;
  const int64_t t0 = steady_now_ns();
  f.publish_ns = t0;
  ctx_.tell_sinks([&](TrackSink& sink) { sink.on_frame(f); });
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
  std::vector<LiveStream*> finished;
  for (;;) {
    const uint32_t seen = ctx_.publish_bell.epoch();
    const bool stopping = ctx_.stopping.load(std::memory_order_acquire);
    const auto scanned = ctx_.streams();
    auto current = scanned;
    // Streams the update stage had finished before this drain: all their
    // frames are in the queue now (update_done is stored after the last
    // push), so once it is drained they are completely published.
    finished.clear();
    bool all_done = true;
    for (auto& st : *scanned) {
      const bool updated = st->update_done.load(std::memory_order_acquire);
      if (updated && !st->publish_done.load(std::memory_order_relaxed))
        finished.push_back(st.get());
      all_done = all_done && updated;
    }
    bool worked = false;
    while (auto f = ctx_.to_publish.try_pop()) {
      publish(current, **f);
      worked = true;
    }
    for (LiveStream* st : finished)
      st->publish_done.store(true, std::memory_order_release);
    // A stream asked to be removed goes once all of it is out (at once for
    // one that had already ended).
    bool retired = false;
    for (auto& st : *scanned)
      if (!st->retired && st->publish_done.load(std::memory_order_relaxed) &&
          st->remove_requested.load(std::memory_order_acquire) && ctx_.retire_stream) {
        st->retired = true;
        ctx_.retire_stream(*st);
        retired = true;
      }
    if (all_done && stopping && !worked && !ctx_.to_publish.has_data()) {
      ctx_.publish_finished.store(true, std::memory_order_release);
      return;
    }
    if (!worked && finished.empty() && !retired)
      ctx_.publish_bell.wait(seen);
  }
}

} // namespace motiontrack::live
