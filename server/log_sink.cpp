#include "server/log_sink.h"

#include <spdlog/spdlog.h>

#include "net/limits.h"

namespace motiontrack {

void LogSink::on_frame(const FrameTracks& f) {
  auto& known = seen_[f.stream_id];
  for (const auto& t : f.tracks)
    if (known.insert(t.id).second)
      spdlog::info("stream {}: track {}{} starts at {:.0f},{:.0f} {:.0f}x{:.0f} (frame {})",
                   f.stream_id, t.id, t.label.empty() ? "" : " (" + net::printable(t.label) + ")",
                   t.result.box.x, t.result.box.y, t.result.box.w, t.result.box.h, f.sequence);
  for (const EndedTrack& e : f.ended) {
    spdlog::info("stream {}: track {} ended: {} (frame {})", f.stream_id, e.id, e.reason,
                 f.sequence);
    known.erase(e.id);
  }
}

void LogSink::on_status(const StreamStatus& s) {
  std::lock_guard lock(mu_);
  if (s.last_error.empty() || s.state == StreamState::Live)
    spdlog::info("stream {}: {}", s.id, to_string(s.state));
  else
    spdlog::warn("stream {}: {} ({})", s.id, to_string(s.state), s.last_error);
}

} // namespace motiontrack
