// The publish stage: hands each finished frame to every sink (DDS, the
// preview encoder, the tests' collectors), in order per stream, and keeps
// the stream's measured fps for the status API.
//
// Reads: the `to_publish` ring (all streams); writes: the stream's
// publish-side counters, its measured fps (under status_mu) and
// publish_done; retires a removed stream once all of it is out.
// Threading: one thread; sinks are called on it and must not block.
#pragma once

#include "pipeline/live/live_stream.h"

namespace motiontrack::live {

class PublishStage {
public:
  explicit PublishStage(PipelineContext& ctx) : ctx_(ctx) {}
  // The stage thread's loop; returns once the pipeline is stopping and
  // every stream's last frame is out.
  void run();

private:
  // `list` is refreshed when the frame's stream is newer than it.
  void publish(std::shared_ptr<const StreamList>& list, FrameTracks& f);

  PipelineContext& ctx_;
};

} // namespace motiontrack::live
