#include "web/requests.h"

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "net/limits.h"

namespace motiontrack::web {

using json = nlohmann::json;

namespace {
int hex_value(char c) {
  if (c >= '0' && c <= '9')
    return c - '0';
  if (c >= 'a' && c <= 'f')
    return c - 'a' + 10;
  if (c >= 'A' && c <= 'F')
    return c - 'A' + 10;
  return -1;
}
} // namespace

std::string percent_decode(std::string_view raw) {
  std::string out;
  out.reserve(raw.size());
  for (size_t i = 0; i < raw.size(); ++i) {
    if (raw[i] == '%' && i + 2 < raw.size()) {
      const int hi = hex_value(raw[i + 1]), lo = hex_value(raw[i + 2]);
      if (hi >= 0 && lo >= 0) {
        out.push_back(char(hi * 16 + lo));
        i += 2;
        continue;
      }
    }
    out.push_back(raw[i]);
  }
  return out;
}

std::vector<std::string> split_path(std::string_view p) {
  std::vector<std::string> parts;
  size_t start = 1;
  while (start <= p.size()) {
    const size_t end = std::min(p.find('/', start), p.size());
    parts.emplace_back(p.substr(start, end - start));
    start = end + 1;
  }
  while (!parts.empty() && parts.back().empty())
    parts.pop_back();
  return parts;
}

std::variant<net::CommandData, std::string> parse_add_target(std::string_view body,
                                                             const std::string& stream_id) {
  json j;
  try {
    j = json::parse(body);
  } catch (const json::exception& e) {
    // parse_error, and out_of_range for a number past a double (1e400)
    return std::string("body is not JSON: ") + e.what();
  }
  if (!j.is_object())
    return std::string("body must be a JSON object");
  net::CommandData c;
  c.kind = net::CommandKind::AddTarget;
  c.stream_id = stream_id;
  float* fields[] = {&c.box.x, &c.box.y, &c.box.w, &c.box.h};
  const char* names[] = {"x", "y", "w", "h"};
  for (int i = 0; i < 4; ++i) {
    const auto it = j.find(names[i]);
    if (it == j.end())
      return std::string("body: '") + names[i] + "' is missing";
    if (!it->is_number())
      return std::string("body: '") + names[i] + "' must be a number, not " +
             net::printable(it->dump());
    // 1e300 is a JSON number but no float: converting it would be undefined
    // behaviour, so it is refused like any bad value.
    const double v = it->get<double>();
    if (!std::isfinite(v) || std::abs(v) > double(std::numeric_limits<float>::max()))
      return std::string("body: '") + names[i] + "' is out of range: " + it->dump();
    *fields[i] = float(v);
  }
  if (const auto it = j.find("label"); it != j.end()) {
    if (!it->is_string())
      return std::string("body: 'label' must be a string");
    c.label = it->get<std::string>();
    if (const std::string why = net::text_problem(c.label, net::kMaxLabelLength); !why.empty())
      return "body: 'label' " + why;
  }
  return c;
}

std::optional<Subscription> parse_subscription(std::string_view message) {
  const json j = json::parse(message, nullptr, false);
  if (!j.is_object())
    return std::nullopt;
  const auto sub = j.find("subscribe");
  if (sub == j.end() || !sub->is_array() || sub->size() > net::kMaxViewerStreams)
    return std::nullopt;
  Subscription s;
  for (const auto& id : *sub) {
    if (!id.is_string())
      continue;
    const auto& text = id.get_ref<const std::string&>();
    if (!net::text_problem(text, net::kMaxStreamIdLength).empty())
      return std::nullopt;
    s.streams.insert(text);
  }
  const auto all = j.find("all_tracks");
  s.all_tracks = all != j.end() && all->is_boolean() && all->get<bool>();
  return s;
}

} // namespace motiontrack::web
