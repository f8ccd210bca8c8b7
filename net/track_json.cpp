#include "net/track_json.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace motiontrack::net {

using json = nlohmann::json;

namespace {

json box_json(const BoxF& b) {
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

template <typename T> T field_of(const json& j, const char* name) {
  const auto it = j.find(name);
  if (it == j.end())
    throw std::runtime_error(std::string("missing \"") + name + "\"");
  return checked<T>(*it, name);
}

BoxF box_from(const json& j, const char* field) {
  if (!j.is_array() || j.size() != 4)
    throw std::runtime_error(std::string("\"") + field + "\": expected [x, y, w, h]");
  BoxF b;
  b.x = checked_number<float>(j[0], field);
  b.y = checked_number<float>(j[1], field);
  b.w = checked_number<float>(j[2], field);
  b.h = checked_number<float>(j[3], field);
  return b;
}

TrackState state_from(const std::string& s) {
  for (const auto st : {TrackState::Tracking, TrackState::Coasting, TrackState::Lost})
    if (s == to_string(st))
      return st;
  throw std::runtime_error("\"state\": unknown state '" + s + "'");
}

} // namespace

template <typename T> T json_field(const json& j, const char* name) {
  return field_of<T>(j, name);
}
template std::string json_field<std::string>(const json&, const char*);
template int64_t json_field<int64_t>(const json&, const char*);
template uint32_t json_field<uint32_t>(const json&, const char*);
template std::vector<int32_t> json_field<std::vector<int32_t>>(const json&, const char*);
template json json_field<json>(const json&, const char*);

json track_to_json(const TrackData& t) {
  json j{{"id", t.track_id},
         {"label", t.label},
         {"state", to_string(t.state)},
         {"confidence", t.confidence},
         {"box", box_json(t.box)},
         {"velocity", {t.vx, t.vy}},
         {"predicted", box_json(t.predicted)},
         {"search_region", box_json(t.search_region)}};
  if (!t.mask_counts.empty())
    j["mask"] = {{"width", t.mask_width}, {"height", t.mask_height}, {"counts", t.mask_counts}};
  if (!t.object_class.empty()) {
    j["class"] = t.object_class;
    j["class_score"] = t.class_score;
  }
  return j;
}

TrackData track_from_json(const json& tj) {
  if (!tj.is_object())
    throw std::runtime_error("\"tracks\": each track must be an object");
  TrackData t;
  t.track_id = field_of<int32_t>(tj, "id");
  t.label = field_of<std::string>(tj, "label");
  if (tj.contains("class")) { // only tracks the object detector started have one
    t.object_class = field_of<std::string>(tj, "class");
    t.class_score = field_of<float>(tj, "class_score");
  }
  t.box = box_from(field_of<json>(tj, "box"), "box");
  t.confidence = field_of<float>(tj, "confidence");
  t.state = state_from(field_of<std::string>(tj, "state"));
  const auto v = field_of<std::vector<float>>(tj, "velocity");
  if (v.size() != 2)
    throw std::runtime_error("\"velocity\": expected [vx, vy]");
  t.vx = v[0];
  t.vy = v[1];
  t.predicted = box_from(field_of<json>(tj, "predicted"), "predicted");
  t.search_region = box_from(field_of<json>(tj, "search_region"), "search_region");
  if (const auto m = tj.find("mask"); m != tj.end()) {
    t.mask_width = field_of<uint32_t>(*m, "width");
    t.mask_height = field_of<uint32_t>(*m, "height");
    t.mask_counts = field_of<std::vector<uint32_t>>(*m, "counts");
  }
  return t;
}

json status_to_json(const StatusData& s) {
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

} // namespace motiontrack::net
