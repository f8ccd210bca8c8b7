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

#include <memory>
#include <mutex>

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
  // Readers matched to the FrameTracks writer (for tests and start-up waits).
  int frame_readers() const;

  struct Entities;

private:
  std::unique_ptr<Entities> e_;
  std::mutex status_mu_;
};

} // namespace motiontrack::net
