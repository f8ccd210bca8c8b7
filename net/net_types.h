// The DDS layer's own data types: what is published and received, in plain
// C++ (the IDL's C structs stay inside net/*.cpp). The server converts the
// pipeline's results into these; clients get them back.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace motiontrack::net {

struct BoxF {
  float x = 0, y = 0, w = 0, h = 0;
};

enum class TrackState : uint8_t { Tracking, Coasting, Lost };
const char* to_string(TrackState s);

struct TrackData {
  std::string stream_id;
  int32_t track_id = 0;
  int64_t frame_seq = 0, capture_ns = 0, publish_ns = 0;
  BoxF box;
  float confidence = 0;
  TrackState state = TrackState::Tracking;
  float vx = 0, vy = 0;
  BoxF predicted, search_region;
  std::array<float, 6> covariance{};
  std::string label;
  uint32_t mask_width = 0, mask_height = 0;
  std::vector<uint32_t> mask_counts; // COCO-style RLE, column-major; empty: no mask
  std::string object_class;          // the object detector's class; "": given by hand
  float class_score = 0;             // the score of the detection that last confirmed it
};

struct FrameData {
  std::string stream_id;
  int64_t frame_seq = 0, capture_ns = 0, publish_ns = 0;
  uint32_t width = 0, height = 0;
  std::vector<TrackData> tracks;
  std::vector<int32_t> ended;
  std::vector<std::string> ended_reasons; // one per ended id ("" when a peer sent none)
};

struct MotionData {
  std::string stream_id;
  int64_t frame_seq = 0;
  std::array<double, 9> h{1, 0, 0, 0, 1, 0, 0, 0, 1};
  bool applied = false, static_camera = false;
};

struct StatusData {
  std::string stream_id, uri, kind;
  uint32_t width = 0, height = 0;
  double fps = 0, measured_fps = 0;
  std::string state;
  uint64_t captured = 0, processed = 0, dropped = 0, skipped = 0, reconnects = 0;
  uint32_t targets = 0;
  std::string last_error;
};

struct PreviewData {
  std::string stream_id;
  int64_t frame_seq = 0, capture_ns = 0, publish_ns = 0;
  uint32_t width = 0, height = 0;               // of the JPEG
  uint32_t source_width = 0, source_height = 0; // of the frame it was made from
  std::vector<uint8_t> jpeg;
};

enum class CommandKind : uint8_t { AddTarget, RemoveTarget, ListTargets, AddStream, RemoveStream };

struct CommandData {
  std::string client_id;
  int64_t request_id = 0;
  CommandKind kind = CommandKind::AddTarget;
  std::string stream_id;
  BoxF box;
  std::string label;
  int32_t track_id = 0;
  std::string server; // AddStream: the server meant
  std::string spec;   // AddStream: the stream entry (YAML)
};

struct ReplyData {
  std::string client_id;
  int64_t request_id = 0;
  bool ok = false;
  bool has_stream = true; // false: the replying server does not have the stream
  std::string error;
  int32_t track_id = 0;
  std::vector<TrackData> targets;
  std::string server; // which server answered (its server.name)
  std::string note;   // ok, but still under way (remove-stream draining)
};

// QoS choices the user can make (the rest is fixed and documented in
// net/README.md).
struct QosParams {
  bool reliable_tracks = false; // Track/FrameTracks: reliable instead of best-effort
  int track_history = 1;        // keep-last depth of Track/FrameTracks
  double deadline_s = 2.0;      // a stream that publishes nothing this long misses its deadline
  double liveliness_s = 2.0;    // a server silent this long is reported not alive
  // Tracks, frames, motion and status are owned exclusively: where two
  // servers publish the same stream (a primary and its standby), readers
  // take the stronger one's samples while it is alive. Writers only.
  int32_t ownership_strength = 100;
};

// DDS Security (authentication, access control, encryption: the OMG
// standard, Cyclone DDS's plugins) for one participant: the folder that
// scripts/make-dds-security.sh made, and which identity in it is this
// program's. Off when dir is empty.
struct DdsSecurity {
  std::string dir;      // identity_ca.pem, permissions_ca.pem, governance.p7s, permissions.p7s
  std::string identity; // DIR/IDENTITY.cert.pem and DIR/IDENTITY.key.pem
  bool enabled() const { return !dir.empty(); }
};

} // namespace motiontrack::net
