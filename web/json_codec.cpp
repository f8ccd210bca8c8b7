#include "web/json_codec.h"

#include <chrono>

namespace motiontrack::web {

double wall_ms_now() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double wall_ms_of_steady(int64_t steady_ns) {
  const auto steady_now = std::chrono::steady_clock::now().time_since_epoch();
  const double wall_now = wall_ms_now();
  const double age_ms =
      (std::chrono::duration<double, std::nano>(steady_now).count() - double(steady_ns)) / 1e6;
  return wall_now - age_ms;
}

namespace {
nlohmann::json box(const net::BoxF& b) {
  return {b.x, b.y, b.w, b.h};
}
} // namespace

nlohmann::json to_json(const net::StatusData& s) {
  return {{"id", s.stream_id},
          {"uri", s.uri},
          {"kind", s.kind},
          {"width", s.width},
          {"height", s.height},
          {"fps", s.fps},
          {"measured_fps", s.measured_fps},
          {"state", s.state},
          {"captured", s.captured},
          {"processed", s.processed},
          {"dropped", s.dropped},
          {"skipped", s.skipped},
          {"reconnects", s.reconnects},
          {"targets", s.targets},
          {"last_error", s.last_error}};
}

nlohmann::json to_json(const net::TrackData& t) {
  nlohmann::json j = {{"id", t.track_id},
                      {"label", t.label},
                      {"state", net::to_string(t.state)},
                      {"confidence", t.confidence},
                      {"box", box(t.box)},
                      {"velocity", {t.vx, t.vy}},
                      {"predicted", box(t.predicted)},
                      {"search", box(t.search_region)}};
  if (!t.mask_counts.empty())
    j["mask"] = {{"w", t.mask_width}, {"h", t.mask_height}, {"counts", t.mask_counts}};
  return j;
}

std::string tracks_message(const net::FrameData& f) {
  nlohmann::json tracks = nlohmann::json::array();
  for (const auto& t : f.tracks)
    tracks.push_back(to_json(t));
  const nlohmann::json j = {{"type", "tracks"},
                            {"stream", f.stream_id},
                            {"seq", f.frame_seq},
                            {"capture_ms", wall_ms_of_steady(f.capture_ns)},
                            {"publish_ms", wall_ms_of_steady(f.publish_ns)},
                            {"gateway_ms", wall_ms_now()},
                            {"width", f.width},
                            {"height", f.height},
                            {"tracks", std::move(tracks)},
                            {"ended", f.ended}};
  return j.dump();
}

std::string preview_message(const net::PreviewData& p) {
  const std::string header = nlohmann::json{
      {"type", "preview"},
      {"stream", p.stream_id},
      {"seq", p.frame_seq},
      {"capture_ms", wall_ms_of_steady(p.capture_ns)},
      {"publish_ms", wall_ms_of_steady(p.publish_ns)},
      {"gateway_ms", wall_ms_now()},
      {"width", p.width},
      {"height", p.height},
      {"source_width", p.source_width},
      {"source_height",
       p.source_height}}.dump();
  std::string out;
  out.reserve(4 + header.size() + p.jpeg.size());
  const uint32_t n = uint32_t(header.size());
  for (int i = 0; i < 4; ++i)
    out.push_back(char((n >> (8 * i)) & 0xff));
  out += header;
  out.append(reinterpret_cast<const char*>(p.jpeg.data()), p.jpeg.size());
  return out;
}

std::string status_message(const std::vector<net::StatusData>& streams) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& s : streams)
    list.push_back(to_json(s));
  return nlohmann::json{{"type", "status"}, {"streams", std::move(list)}}.dump();
}

} // namespace motiontrack::web
