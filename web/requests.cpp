#include "web/requests.h"

#include <cmath>
#include <limits>

#include <civetweb.h>
#include <nlohmann/json.hpp>

#include "net/limits.h"

namespace motiontrack::web {

using json = nlohmann::json;

std::string percent_decode(std::string_view raw) {
  // civetweb's own decoder, form decoding off ("+" stays); a decoded path
  // is never longer than its source.
  std::string out(raw.size() + 1, '\0');
  const int n = mg_url_decode(raw.data(), int(raw.size()), out.data(), int(out.size()), 0);
  out.resize(n < 0 ? 0 : size_t(n));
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

namespace {

// A request body that must be one JSON object, or why it is not. A
// refusal names the last key read before the problem (a label with bytes
// that are not UTF-8 is refused at its key), and quotes nothing raw.
std::variant<json, std::string> parse_object(std::string_view body) {
  std::string last_key;
  const json::parser_callback_t note_keys = [&](int, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::key && parsed.is_string())
      last_key = parsed.get<std::string>();
    return true;
  };
  json j;
  try {
    j = json::parse(body, note_keys);
  } catch (const json::exception& e) {
    // parse_error, and out_of_range for a number past a double (1e400)
    const std::string where = last_key.empty() ? "" : " at '" + net::printable(last_key) + "'";
    return "body is not JSON" + where + ": " + net::printable(e.what(), 300);
  }
  if (!j.is_object())
    return std::string("body must be a JSON object");
  return j;
}

} // namespace

std::variant<net::CommandData, std::string> parse_add_target(std::string_view body,
                                                             const std::string& stream_id) {
  auto parsed = parse_object(body);
  if (auto* why = std::get_if<std::string>(&parsed))
    return std::move(*why);
  const json& j = std::get<json>(parsed);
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

std::variant<net::CommandData, std::string> parse_add_stream(std::string_view body) {
  auto parsed = parse_object(body);
  if (auto* why = std::get_if<std::string>(&parsed))
    return std::move(*why);
  const json& j = std::get<json>(parsed);
  const auto text = [&](const char* key, std::string& out) -> std::string {
    const auto it = j.find(key);
    if (it == j.end())
      return {};
    if (!it->is_string())
      return std::string("body: '") + key + "' must be a string";
    out = it->get<std::string>();
    return {};
  };
  net::CommandData c;
  c.kind = net::CommandKind::AddStream;
  std::string id, uri;
  for (const auto& [key, out] : {std::pair<const char*, std::string*>{"server", &c.server},
                                 {"entry", &c.spec},
                                 {"id", &id},
                                 {"uri", &uri}})
    if (std::string why = text(key, *out); !why.empty())
      return why;
  if (c.server.empty())
    return std::string("body: 'server' is missing (the server's server.name)");
  if (const std::string why = net::text_problem(c.server, net::kMaxServerNameLength); !why.empty())
    return "body: 'server' " + why;
  if (c.spec.empty() == (id.empty() || uri.empty()))
    return std::string("body: give 'entry' (a stream entry in YAML) or 'id' and 'uri'");
  if (c.spec.empty()) // JSON strings are YAML's double-quoted scalars
    c.spec = "id: " + json(id).dump() + "\nuri: " + json(uri).dump() + "\n";
  if (const std::string why = net::spec_problem(c.spec); !why.empty())
    return "body: 'entry' " + why;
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
