// What the gateway reads from browsers, as pure functions of the bytes, so
// that every check is in one place, unit-tested and fuzzed
// (tests/fuzz/fuzz_web_requests.cpp) without a socket:
// - an API path, percent-decoded and split into its segments;
// - the JSON bodies of POST /api/streams/<id>/targets and POST /api/streams;
// - a WebSocket message subscribing a viewer to streams.
// Every refusal says what was wrong, naming the field.
#pragma once

#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "net/net_types.h"

namespace motiontrack::web {

// "%xx" decoded (a bad escape is kept as it is; "+" stays "+"), NULs kept.
std::string percent_decode(std::string_view raw);
// "/api/streams/a/" → {"api", "streams", "a"}: segments between slashes,
// trailing empty ones dropped.
std::vector<std::string> split_path(std::string_view path);

// The body of an add-target request: {"x", "y", "w", "h": numbers that fit
// a float, "label": optional string within net::kMaxLabelLength}. Either the
// command (kind AddTarget, stream_id set) or the refusal's message.
std::variant<net::CommandData, std::string> parse_add_target(std::string_view body,
                                                             const std::string& stream_id);

// The body of an add-stream request: {"server": its server.name, and
// "entry": a stream entry in YAML (a config's keys), or "id" and "uri"}.
// The entry itself is read by the server, by the config's rules.
std::variant<net::CommandData, std::string> parse_add_stream(std::string_view body);

struct Subscription {
  std::set<std::string> streams;
  bool all_tracks = false;
};
// {"subscribe": ["stream", ...], "all_tracks": false}. nullopt: not a
// subscription, or one past the limits (more than net::kMaxViewerStreams
// ids, an id that fails net::text_problem): ignored whole. Ids that are not
// strings are skipped.
std::optional<Subscription> parse_subscription(std::string_view message);

} // namespace motiontrack::web
