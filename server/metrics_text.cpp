#include "server/metrics_text.h"

#include <cstdio>
#include <sstream>

namespace motiontrack {

namespace {

// Label values are stream ids from the config: escape what the format asks.
std::string escape(const std::string& v) {
  std::string out;
  for (char c : v) {
    if (c == '\\' || c == '"')
      out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

void header(std::ostringstream& o, const char* name, const char* type, const char* help) {
  o << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}

// A metric with one value and no labels.
template <typename T>
void single(std::ostringstream& o, const char* name, const char* type, const char* help, T value) {
  header(o, name, type, help);
  o << name << ' ' << value << '\n';
}

void summary(std::ostringstream& o, const char* name, const std::string& labels,
             const LatencyHistogram& h) {
  for (double q : {0.5, 0.9, 0.99})
    o << name << '{' << labels << ",quantile=\"" << q << "\"} " << h.quantile_s(q) << '\n';
  o << name << "_sum{" << labels << "} " << h.sum_s() << '\n';
  o << name << "_count{" << labels << "} " << h.count() << '\n';
}

} // namespace

std::string prometheus_text(const std::vector<StreamMetrics>& streams, int workers) {
  std::ostringstream o;
  o.precision(6);
  header(o, "motiontrack_detection_workers", "gauge", "Detection workers (one network each).");
  o << "motiontrack_detection_workers " << workers << '\n';

  const auto counter = [&](const char* name, const char* help, auto value) {
    header(o, name, "counter", help);
    for (const auto& m : streams)
      o << name << "{stream=\"" << escape(m.status.id) << "\"} " << value(m.status) << '\n';
  };
  counter("motiontrack_frames_captured_total", "Frames read (decoded) from the source.",
          [](const StreamStatus& s) { return s.captured; });
  counter("motiontrack_frames_processed_total", "Frames tracked and published.",
          [](const StreamStatus& s) { return s.processed; });
  counter("motiontrack_frames_dropped_total",
          "Live frames dropped before the costly stages because the pipeline was behind.",
          [](const StreamStatus& s) { return s.dropped; });
  counter("motiontrack_frames_skipped_total", "Frames that could not be decoded (skipped).",
          [](const StreamStatus& s) { return s.skipped; });
  counter("motiontrack_reconnects_total", "Times the source was opened again after a loss.",
          [](const StreamStatus& s) { return s.reconnects; });

  header(o, "motiontrack_stream_fps", "gauge", "Frames published per second (last 2 s).");
  for (const auto& m : streams)
    o << "motiontrack_stream_fps{stream=\"" << escape(m.status.id) << "\"} "
      << m.status.measured_fps << '\n';
  header(o, "motiontrack_stream_targets", "gauge", "Targets tracked (and adds pending).");
  for (const auto& m : streams)
    o << "motiontrack_stream_targets{stream=\"" << escape(m.status.id) << "\"} " << m.status.targets
      << '\n';
  header(o, "motiontrack_stream_state", "gauge", "1 for the stream's current state.");
  for (const auto& m : streams)
    for (StreamState st : {StreamState::Connecting, StreamState::Live, StreamState::Reconnecting,
                           StreamState::Ended, StreamState::Failed})
      o << "motiontrack_stream_state{stream=\"" << escape(m.status.id) << "\",state=\""
        << to_string(st) << "\"} " << (m.status.state == st) << '\n';

  header(o, "motiontrack_queue_depth", "gauge", "Frames waiting between two stages.");
  static const char* queues[] = {"capture", "flow_to_homography", "homography_to_prediction",
                                 "publish"};
  for (const auto& m : streams)
    for (int i = 0; i < 4; ++i)
      o << "motiontrack_queue_depth{stream=\"" << escape(m.status.id) << "\",queue=\"" << queues[i]
        << "\"} " << m.queue_depth[i] << '\n';

  header(o, "motiontrack_stage_seconds", "summary",
         "Time a frame spends in each stage (detection: from the first job queued to the "
         "last target done; objects: one run of the object detector, within detection).");
  for (const auto& m : streams)
    for (int i = 0; i < kStageCount; ++i)
      summary(o, "motiontrack_stage_seconds",
              "stream=\"" + escape(m.status.id) + "\",stage=\"" + to_string(Stage(i)) + "\"",
              *m.stage[i]);
  header(o, "motiontrack_capture_to_publish_seconds", "summary",
         "From the frame's capture to its tracks handed to the sinks.");
  for (const auto& m : streams)
    summary(o, "motiontrack_capture_to_publish_seconds", "stream=\"" + escape(m.status.id) + "\"",
            *m.capture_to_publish);
  return o.str();
}

std::string status_line(const StreamMetrics& m) {
  const StreamStatus& s = m.status;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "stream %s: %s, %.1f fps, %d targets, %llu processed, %llu dropped, %llu skipped, "
                "%llu reconnects, latency p50 %.1f ms p99 %.1f ms, detection p50 %.1f ms",
                s.id.c_str(), to_string(s.state), s.measured_fps, s.targets,
                (unsigned long long)s.processed, (unsigned long long)s.dropped,
                (unsigned long long)s.skipped, (unsigned long long)s.reconnects,
                m.capture_to_publish->quantile_s(0.5) * 1e3,
                m.capture_to_publish->quantile_s(0.99) * 1e3,
                m.stage[int(Stage::Detection)]->quantile_s(0.5) * 1e3);
  return buf;
}

std::string preview_prometheus_text(uint64_t published, uint64_t replaced, double encode_ms_mean) {
  std::ostringstream o;
  o.precision(6);
  single(o, "motiontrack_preview_pictures_total", "counter",
         "Preview pictures encoded and published (only for watched streams).", published);
  single(o, "motiontrack_preview_replaced_total", "counter",
         "Preview pictures replaced by a newer one before they were encoded.", replaced);
  single(o, "motiontrack_preview_encode_seconds_mean", "gauge",
         "Mean time to downscale and JPEG-encode one preview picture.", encode_ms_mean / 1000);
  return o.str();
}

std::string faults_prometheus_text(const std::map<std::string, uint64_t>& faults) {
  std::ostringstream o;
  header(o, "motiontrack_faults_total", "counter",
         "Exceptions contained where they happened (a sink, a detector call, a mask), by where; "
         "the frame went on.");
  for (const auto& [where, n] : faults)
    o << "motiontrack_faults_total{where=\"" << where << "\"} " << n << '\n';
  return o.str();
}

std::string heap_prometheus_text(size_t in_use, size_t free_kept) {
  std::ostringstream o;
  single(o, "motiontrack_heap_in_use_bytes", "gauge",
         "Heap bytes the server holds (glibc's count; a leak grows this).", in_use);
  single(o, "motiontrack_heap_free_kept_bytes", "gauge",
         "Heap bytes freed and kept by the allocator for reuse (counted in resident memory).",
         free_kept);
  return o.str();
}

} // namespace motiontrack
