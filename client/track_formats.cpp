#include "client/track_formats.h"

#include <stdexcept>

#include "net/track_json.h"
#include "pipeline/eval/sequence.h"

namespace motiontrack {

using json = nlohmann::json;

json frame_to_json(const net::FrameData& f) {
  json j{{"stream", f.stream_id},      {"frame", f.frame_seq},
         {"capture_ns", f.capture_ns}, {"publish_ns", f.publish_ns},
         {"width", f.width},           {"height", f.height},
         {"ended", f.ended},           {"ended_reasons", f.ended_reasons}};
  j["tracks"] = json::array();
  for (const auto& t : f.tracks)
    j["tracks"].push_back(net::track_to_json(t));
  return j;
}

net::FrameData frame_from_json(const json& j) {
  if (!j.is_object())
    throw std::runtime_error("a frame must be a JSON object");
  net::FrameData f;
  f.stream_id = net::json_field<std::string>(j, "stream");
  f.frame_seq = net::json_field<int64_t>(j, "frame");
  f.capture_ns = net::json_field<int64_t>(j, "capture_ns");
  f.publish_ns = net::json_field<int64_t>(j, "publish_ns");
  f.width = net::json_field<uint32_t>(j, "width");
  f.height = net::json_field<uint32_t>(j, "height");
  f.ended = net::json_field<std::vector<int32_t>>(j, "ended");
  // Recordings made before reasons were kept have none.
  if (j.contains("ended_reasons")) {
    const json reasons = net::json_field<json>(j, "ended_reasons");
    if (!reasons.is_array() || reasons.size() != f.ended.size())
      throw std::runtime_error("\"ended_reasons\": expected one string per \"ended\" id");
    for (const json& r : reasons) {
      if (!r.is_string())
        throw std::runtime_error("\"ended_reasons\": expected strings");
      f.ended_reasons.push_back(r.get<std::string>());
    }
  }
  const json tracks = net::json_field<json>(j, "tracks");
  if (!tracks.is_array())
    throw std::runtime_error("\"tracks\": expected an array");
  for (const json& tj : tracks) {
    net::TrackData t = net::track_from_json(tj);
    t.stream_id = f.stream_id;
    t.frame_seq = f.frame_seq;
    f.tracks.push_back(std::move(t));
  }
  return f;
}

std::string frame_to_mot(const net::FrameData& f) {
  std::string out;
  for (const auto& t : f.tracks) {
    if (t.state == net::TrackState::Lost)
      continue;
    out += eval::mot_line(int(f.frame_seq + 1), t.track_id, {t.box.x, t.box.y, t.box.w, t.box.h},
                          t.confidence);
    out += '\n';
  }
  return out;
}

RecordingReader::RecordingReader(const std::string& path)
    : path_(path), file_(std::fopen(path.c_str(), "rb")) {
  if (!file_)
    throw std::runtime_error(path + ": cannot open the recording");
}

RecordingReader::~RecordingReader() {
  std::fclose(file_);
}

bool RecordingReader::next(net::FrameData& out, const std::string& stream) {
  std::string line;
  for (;;) {
    line.clear();
    int c = 0;
    while ((c = std::fgetc(file_)) != EOF && c != '\n') {
      if (line.size() >= kMaxLineBytes)
        throw std::runtime_error(path_ + ":" + std::to_string(line_ + 1) + ": a line longer than " +
                                 std::to_string(kMaxLineBytes >> 20) + " MiB");
      line += char(c);
    }
    if (c == EOF && line.empty())
      return false;
    ++line_;
    if (line.empty() || line == "\r")
      continue;
    try {
      out = frame_from_json(json::parse(line));
    } catch (const std::exception& e) {
      throw std::runtime_error(path_ + ":" + std::to_string(line_) + ": " + e.what());
    }
    if (stream.empty() || out.stream_id == stream)
      return true;
  }
}

} // namespace motiontrack
