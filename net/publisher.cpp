#include "net/publisher.h"

#include <vector>

#include "net/dds_check.h"
#include "net/topics.h"
#include "net/wire_convert.h"

namespace motiontrack::net {

struct Publisher::Entities {
  Entity frames, tracks, motion, status;
};

Publisher::Publisher(Participant& p, const QosParams& qos) : e_(std::make_unique<Entities>()) {
  const Topics t = create_topics(p.handle());
  Qos tq;
  track_qos(tq.q, qos);
  writer_strength(tq.q, qos);
  e_->frames = Entity(
      check(dds_create_writer(p.handle(), t.frames, tq.q, nullptr), "create FrameTracks writer"));
  e_->tracks =
      Entity(check(dds_create_writer(p.handle(), t.tracks, tq.q, nullptr), "create Track writer"));
  e_->motion = Entity(
      check(dds_create_writer(p.handle(), t.motion, tq.q, nullptr), "create CameraMotion writer"));
  Qos sq;
  status_qos(sq.q, qos);
  writer_strength(sq.q, qos);
  e_->status = Entity(
      check(dds_create_writer(p.handle(), t.status, sq.q, nullptr), "create StreamStatus writer"));
}

Publisher::~Publisher() = default;

void Publisher::publish_frame(const FrameData& f) {
  std::vector<motiontrack_wire_Track> tracks;
  std::vector<char*> reasons;
  const motiontrack_wire_FrameTracks w = wire::to_wire(f, tracks, reasons);
  // FrameTracks first: the whole-frame sample is what overlays wait for.
  check(dds_write(e_->frames.get(), &w), "write FrameTracks");
  for (const auto& t : tracks)
    check(dds_write(e_->tracks.get(), &t), "write Track");
  // A track that ended: its instance is disposed, so readers see it go.
  for (const int32_t id : f.ended) {
    const motiontrack_wire_Track key = wire::track_key(f.stream_id, id);
    check(dds_dispose(e_->tracks.get(), &key), "dispose Track");
  }
}

void Publisher::publish_motion(const MotionData& m) {
  const motiontrack_wire_CameraMotion w = wire::to_wire(m);
  check(dds_write(e_->motion.get(), &w), "write CameraMotion");
}

void Publisher::publish_status(const StatusData& s) {
  const motiontrack_wire_StreamStatus w = wire::to_wire(s);
  std::lock_guard lock(status_mu_);
  check(dds_write(e_->status.get(), &w), "write StreamStatus");
}

void Publisher::publish_statuses(const std::function<std::vector<StatusData>()>& now) {
  std::lock_guard lock(status_mu_);
  for (const StatusData& s : now()) {
    const motiontrack_wire_StreamStatus w = wire::to_wire(s);
    check(dds_write(e_->status.get(), &w), "write StreamStatus");
  }
}

void Publisher::dispose_stream(const std::string& stream_id,
                               const std::vector<int32_t>& track_ids) {
  for (const int32_t id : track_ids) {
    const motiontrack_wire_Track key = wire::track_key(stream_id, id);
    check(dds_dispose(e_->tracks.get(), &key), "dispose Track");
  }
  // A last sample says why it goes (a dispose alone looks like a writer
  // that went away to a late reader), then the instance is disposed.
  StatusData s;
  s.stream_id = stream_id;
  s.state = "removed";
  const motiontrack_wire_StreamStatus w = wire::to_wire(s);
  std::lock_guard lock(status_mu_);
  check(dds_write(e_->status.get(), &w), "write StreamStatus");
  check(dds_dispose(e_->status.get(), &w), "dispose StreamStatus");
}

int Publisher::frame_readers() const {
  dds_publication_matched_status_t m{};
  dds_get_publication_matched_status(e_->frames.get(), &m);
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
