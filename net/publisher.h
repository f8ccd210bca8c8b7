// The server side of the DDS layer: writes Track, FrameTracks,
// CameraMotion and StreamStatus, and disposes a track's instance when it
// ends. QoS per topic (see net/README.md): tracks best-effort keep-last
// (reliable as an option), status reliable and transient-local keep-last 1,
// deadline and liveliness on all. Writes never block: every writer is
// keep-last, so a slow reader loses the oldest samples, not the pipeline's
// time. Called from one thread at a time per method group (the publish
// stage for frames, any thread for status: status writes are serialised
// inside).
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "net/net_types.h"
#include "net/participant.h"

namespace motiontrack::net {

class Publisher {
public:
  Publisher(Participant& participant, const QosParams& qos = {});
  ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // FrameTracks, every Track of it, and a dispose of each ended track.
  void publish_frame(const FrameData& frame);
  void publish_motion(const MotionData& motion);
  void publish_status(const StatusData& status);
  // Every stream's status as `now` says it, written under the same lock as
  // dispose_stream, so that a periodic round cannot write a stream back
  // after it was disposed (now() is called with the lock held).
  void publish_statuses(const std::function<std::vector<StatusData>()>& now);
  // A stream removed at runtime: a last status with state "removed", then
  // its status instance and its tracks' instances disposed, so readers see
  // it go (not "server lost").
  void dispose_stream(const std::string& stream_id, const std::vector<int32_t>& track_ids);
  // Readers matched to the FrameTracks writer (for tests and start-up waits).
  int frame_readers() const;

  struct Entities;

private:
  std::unique_ptr<Entities> e_;
  std::mutex status_mu_;
};

} // namespace motiontrack::net
