// The gateway's messages to browsers and its JSON API, in one place, so
// that the WebSocket and HTTP sides say the same thing the same way (and
// the page's app.js reads exactly these fields).
//
// Times: the server stamps frames with its steady clock (CLOCK_MONOTONIC);
// a browser has wall-clock time. The gateway turns one into the other with
// its own clock pair, read at the same instant — exact when the gateway
// runs on the server's host, as in the benchmarks; off by the hosts'
// monotonic offset otherwise.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "net/net_types.h"

namespace motiontrack::web {

// Milliseconds of wall-clock time for a steady-clock nanosecond stamp.
double wall_ms_of_steady(int64_t steady_ns);
double wall_ms_now();

// {"type":"tracks", "stream", "seq", "capture_ms", "publish_ms",
//  "gateway_ms", "width", "height", "tracks":[...], "ended":[...]}, each
// track in the one encoding of net/track_json.h.
std::string tracks_message(const net::FrameData& f);
// A binary message: a 4-byte little-endian header length, the JSON header
// {"type":"preview", "stream", "seq", "capture_ms", "publish_ms",
// "gateway_ms", "width", "height", "source_width", "source_height"}, then
// the JPEG bytes.
std::string preview_message(const net::PreviewData& p);
std::string status_message(const std::vector<net::StatusData>& streams);

} // namespace motiontrack::web
