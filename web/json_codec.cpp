#include "web/json_codec.h"

#include "net/track_json.h"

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

std::string tracks_message(const net::FrameData& f) {
  nlohmann::json tracks = nlohmann::json::array();
  for (const auto& t : f.tracks)
    tracks.push_back(net::track_to_json(t));
  const nlohmann::json j = {{"type", "tracks"},
                            {"stream", f.stream_id},
                            {"seq", f.frame_seq},
                            {"capture_ms", wall_ms_of_steady(f.capture_ns)},
                            {"publish_ms", wall_ms_of_steady(f.publish_ns)},
                            {"gateway_ms", wall_ms_now()},
                            {"width", f.width},
                            {"height", f.height},
                            {"tracks", std::move(tracks)},
                            {"ended", f.ended},
                            {"ended_reasons", f.ended_reasons}};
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
    list.push_back(net::status_to_json(s));
  return nlohmann::json{{"type", "status"}, {"streams", std::move(list)}}.dump();
}

} // namespace motiontrack::web
