#include "server/track_formats.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include "pipeline/eval/sequence.h"

namespace motiontrack {

using json = nlohmann::json;

namespace {

json box_json(const net::BoxF& b) {
  return {b.x, b.y, b.w, b.h};
}

// A JSON value as T, checked: a number out of T's range (3.3e110 as an
// int, 1e300 as a float) would be undefined behaviour in the conversion, so
// it is refused like a wrong type. Strings and containers convert as json
// does; containers of numbers element by element.
template <typename T> T checked(const json& v, const std::string& name);

template <typename T> T checked_number(const json& v, const std::string& name) {
  const auto bad = [&] { return std::runtime_error("\"" + name + "\": not a number in range"); };
  if constexpr (std::is_integral_v<T>) {
    if (v.is_number_unsigned()) {
      const auto u = v.get<uint64_t>();
      if (u > uint64_t(std::numeric_limits<T>::max()))
        throw bad();
      return T(u);
    }
    if (!v.is_number_integer())
      throw bad();
    const auto i = v.get<int64_t>();
    if (i < int64_t(std::numeric_limits<T>::lowest()) ||
        (i > 0 && uint64_t(i) > uint64_t(std::numeric_limits<T>::max())))
      throw bad();
    return T(i);
  } else {
    if (!v.is_number())
      throw bad();
    const double d = v.get<double>();
    if (!std::isfinite(d) || std::abs(d) > double(std::numeric_limits<T>::max()))
      throw bad();
    return T(d);
  }
}

template <typename T> T checked(const json& v, const std::string& name) {
  if constexpr (std::is_arithmetic_v<T>) {
    return checked_number<T>(v, name);
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string())
      throw std::runtime_error("\"" + name + "\": expected a string");
    return v.get<std::string>();
  } else if constexpr (std::is_same_v<T, json>) {
    return v;
  } else { // a vector of numbers
    if (!v.is_array())
      throw std::runtime_error("\"" + name + "\": expected an array");
    T out;
    for (const json& e : v)
      out.push_back(checked_number<typename T::value_type>(e, name));
    return out;
  }
}

template <typename T> T field(const json& j, const char* name) {
  const auto it = j.find(name);
  if (it == j.end())
    throw std::runtime_error(std::string("missing \"") + name + "\"");
  return checked<T>(*it, name);
}

net::BoxF box_from(const json& j, const char* field) {
  if (!j.is_array() || j.size() != 4)
    throw std::runtime_error(std::string("\"") + field + "\": expected [x, y, w, h]");
  net::BoxF b;
  b.x = checked_number<float>(j[0], field);
  b.y = checked_number<float>(j[1], field);
  b.w = checked_number<float>(j[2], field);
  b.h = checked_number<float>(j[3], field);
  return b;
}

net::TrackState state_from(const std::string& s) {
  for (const auto st :
       {net::TrackState::Tracking, net::TrackState::Coasting, net::TrackState::Lost})
    if (s == net::to_string(st))
      return st;
  throw std::runtime_error("\"state\": unknown state '" + s + "'");
}

} // namespace

json frame_to_json(const net::FrameData& f) {
  json j{{"stream", f.stream_id},
         {"frame", f.frame_seq},
         {"capture_ns", f.capture_ns},
         {"publish_ns", f.publish_ns},
         {"width", f.width},
         {"height", f.height},
         {"ended", f.ended}};
  j["tracks"] = json::array();
  for (const auto& t : f.tracks) {
    json tj{{"id", t.track_id},
            {"label", t.label},
            {"box", box_json(t.box)},
            {"confidence", t.confidence},
            {"state", net::to_string(t.state)},
            {"velocity", {t.vx, t.vy}},
            {"predicted", box_json(t.predicted)},
            {"search_region", box_json(t.search_region)}};
    if (!t.mask_counts.empty())
      tj["mask"] = {{"width", t.mask_width}, {"height", t.mask_height}, {"counts", t.mask_counts}};
    j["tracks"].push_back(std::move(tj));
  }
  return j;
}

net::FrameData frame_from_json(const json& j) {
  if (!j.is_object())
    throw std::runtime_error("a frame must be a JSON object");
  net::FrameData f;
  f.stream_id = field<std::string>(j, "stream");
  f.frame_seq = field<int64_t>(j, "frame");
  f.capture_ns = field<int64_t>(j, "capture_ns");
  f.publish_ns = field<int64_t>(j, "publish_ns");
  f.width = field<uint32_t>(j, "width");
  f.height = field<uint32_t>(j, "height");
  f.ended = field<std::vector<int32_t>>(j, "ended");
  const json tracks = field<json>(j, "tracks");
  if (!tracks.is_array())
    throw std::runtime_error("\"tracks\": expected an array");
  for (const json& tj : tracks) {
    if (!tj.is_object())
      throw std::runtime_error("\"tracks\": each track must be an object");
    net::TrackData t;
    t.stream_id = f.stream_id;
    t.frame_seq = f.frame_seq;
    t.track_id = field<int32_t>(tj, "id");
    t.label = field<std::string>(tj, "label");
    t.box = box_from(field<json>(tj, "box"), "box");
    t.confidence = field<float>(tj, "confidence");
    t.state = state_from(field<std::string>(tj, "state"));
    const auto v = field<std::vector<float>>(tj, "velocity");
    if (v.size() != 2)
      throw std::runtime_error("\"velocity\": expected [vx, vy]");
    t.vx = v[0];
    t.vy = v[1];
    t.predicted = box_from(field<json>(tj, "predicted"), "predicted");
    t.search_region = box_from(field<json>(tj, "search_region"), "search_region");
    if (const auto m = tj.find("mask"); m != tj.end()) {
      t.mask_width = field<uint32_t>(*m, "width");
      t.mask_height = field<uint32_t>(*m, "height");
      t.mask_counts = field<std::vector<uint32_t>>(*m, "counts");
    }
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
