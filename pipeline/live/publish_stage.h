// The publish stage: hands each finished frame to every sink (DDS, the
// preview encoder, the tests' collectors), in order per stream, and keeps
// the stream's measured fps and last tracks for the status API.
//
// Reads: the `to_publish` ring (all streams); writes: the stream's
// publish-side counters and, under status_mu, its last tracks.
// Threading: one thread; sinks are called on it and must not block.
#pragma once

#include "pipeline/live/live_stream.h"

namespace motiontrack::live {

class PublishStage {
public:
  explicit PublishStage(PipelineContext& ctx) : ctx_(ctx) {}
  // The stage thread's loop; returns once every stream's last frame is out.
  void run();

private:
  void publish(FrameTracks& f);

  PipelineContext& ctx_;
};

} // namespace motiontrack::live
