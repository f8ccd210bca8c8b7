#include "net/publisher.h"

#include <vector>

#include "net/dds_check.h"
#include "net/topics.h"
#include "net/wire_convert.h"

namespace motiontrack::net {

struct Publisher::Entities {
  dds_entity_t frames = 0, tracks = 0, motion = 0, status = 0;
};

Publisher::Publisher(Participant& p, const QosParams& qos) : e_(std::make_unique<Entities>()) {
  const Topics t = create_topics(p.handle());
  Qos tq;
  track_qos(tq.q, qos);
  writer_strength(tq.q, qos);
  e_->frames =
      check(dds_create_writer(p.handle(), t.frames, tq.q, nullptr), "create FrameTracks writer");
  e_->tracks = check(dds_create_writer(p.handle(), t.tracks, tq.q, nullptr), "create Track writer");
  e_->motion =
      check(dds_create_writer(p.handle(), t.motion, tq.q, nullptr), "create CameraMotion writer");
  Qos sq;
  status_qos(sq.q, qos);
  writer_strength(sq.q, qos);
  e_->status =
      check(dds_create_writer(p.handle(), t.status, sq.q, nullptr), "create StreamStatus writer");
}

Publisher::~Publisher() {
  for (dds_entity_t w : {e_->frames, e_->tracks, e_->motion, e_->status})
    dds_delete(w); // an error only when the participant has gone first, taking them along
}

void Publisher::publish_frame(const FrameData& f) {
  std::vector<motiontrack_wire_Track> tracks;
  tracks.reserve(f.tracks.size());
  for (const auto& t : f.tracks)
    tracks.push_back(wire::to_wire(t));
  // FrameTracks first: the whole-frame sample is what overlays wait for.
  motiontrack_wire_FrameTracks w{};
  w.stream_id = wire::cstr(f.stream_id);
  w.frame_seq = f.frame_seq;
  w.capture_ns = f.capture_ns;
  w.publish_ns = f.publish_ns;
  w.width = f.width;
  w.height = f.height;
  w.tracks._length = w.tracks._maximum = uint32_t(tracks.size());
  w.tracks._buffer = tracks.data();
  w.ended._length = w.ended._maximum = uint32_t(f.ended.size());
  w.ended._buffer = const_cast<int32_t*>(f.ended.data());
  check(dds_write(e_->frames, &w), "write FrameTracks");
  for (const auto& t : tracks)
    check(dds_write(e_->tracks, &t), "write Track");
  // A track that ended: its instance is disposed, so readers see it go.
  for (const int32_t id : f.ended) {
    motiontrack_wire_Track key{};
    key.stream_id = wire::cstr(f.stream_id);
    key.track_id = id;
    key.label = wire::cstr({});
    check(dds_dispose(e_->tracks, &key), "dispose Track");
  }
}

void Publisher::publish_motion(const MotionData& m) {
  motiontrack_wire_CameraMotion w{};
  w.stream_id = wire::cstr(m.stream_id);
  w.frame_seq = m.frame_seq;
  for (int i = 0; i < 9; ++i)
    w.h[i] = m.h[i];
  w.applied = m.applied;
  w.static_camera = m.static_camera;
  check(dds_write(e_->motion, &w), "write CameraMotion");
}

void Publisher::publish_status(const StatusData& s) {
  const motiontrack_wire_StreamStatus w = wire::to_wire(s);
  std::lock_guard lock(status_mu_);
  check(dds_write(e_->status, &w), "write StreamStatus");
}

void Publisher::publish_statuses(const std::function<std::vector<StatusData>()>& now) {
  std::lock_guard lock(status_mu_);
  for (const StatusData& s : now()) {
    const motiontrack_wire_StreamStatus w = wire::to_wire(s);
    check(dds_write(e_->status, &w), "write StreamStatus");
  }
}

void Publisher::dispose_stream(const std::string& stream_id,
                               const std::vector<int32_t>& track_ids) {
  for (const int32_t id : track_ids) {
    motiontrack_wire_Track key{};
    key.stream_id = wire::cstr(stream_id);
    key.track_id = id;
    key.label = wire::cstr({});
    check(dds_dispose(e_->tracks, &key), "dispose Track");
  }
  // A last sample says why it goes (a dispose alone looks like a writer
  // that went away to a late reader), then the instance is disposed.
  StatusData s;
  s.stream_id = stream_id;
  s.state = "removed";
  const motiontrack_wire_StreamStatus w = wire::to_wire(s);
  std::lock_guard lock(status_mu_);
  check(dds_write(e_->status, &w), "write StreamStatus");
  check(dds_dispose(e_->status, &w), "dispose StreamStatus");
}

int Publisher::frame_readers() const {
  dds_publication_matched_status_t m{};
  dds_get_publication_matched_status(e_->frames, &m);
  return int(m.current_count);
}

const char* to_string(TrackState s) {
  switch (s) {
  case TrackState::Tracking:
    return "tracking";
  case TrackState::Coasting:
    return "coasting";
  case TrackState::Lost:
    return "lost";
  }
  return "?";
}

} // namespace motiontrack::net
