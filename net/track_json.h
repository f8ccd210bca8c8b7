// The one JSON encoding of what the server publishes, shared by every
// reader that writes JSON: the gateway's WebSocket, the client's --json
// lines and its recordings. A track is
//   {"id", "label", "state", "confidence", "box": [x, y, w, h],
//    "velocity": [vx, vy], "predicted": [x, y, w, h], "search_region": [...],
//    "mask": {"width", "height", "counts"}}   (mask only when there is one)
// and a stream's status {"id", "uri", "kind", "width", "height", "fps",
// "measured_fps", "state", "captured", "processed", "dropped", "skipped",
// "reconnects", "targets", "last_error"}.
#pragma once

#include <nlohmann/json.hpp>

#include "net/net_types.h"

namespace motiontrack::net {

nlohmann::json track_to_json(const TrackData& t);

// The inverse of track_to_json, every field checked (a number out of its
// type's range is refused like a wrong type). Throws std::runtime_error
// naming the field. Leaves stream_id and frame_seq to the caller (a frame's).
TrackData track_from_json(const nlohmann::json& j);

nlohmann::json status_to_json(const StatusData& s);

// A field of a JSON object as T, checked as track_from_json checks its own;
// throws naming the field when it is missing or not a T.
template <typename T> T json_field(const nlohmann::json& j, const char* name);

} // namespace motiontrack::net
