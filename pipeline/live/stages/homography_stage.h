// The homography stage: H from the stream's reference to the frame
// (StreamMotion::fit: RHO and the refit), and the slice hand-over, which
// it flags on the packet for the update stage's tracker.
//
// Reads: the `flowed` ring; writes: the packet's motion, and pushes it to
// the `fitted` ring; publishes fitted_upto (release) for the flow stage.
// Threading: one thread serves every stream; the same stream's flow of
// frame k+1 waits for this stage's frame k.
#pragma once

#include "pipeline/live/live_stream.h"

namespace motiontrack::live {

class HomographyStage {
public:
  explicit HomographyStage(PipelineContext& ctx) : ctx_(ctx) {}
  bool process(LiveStream& s);
  bool done(const LiveStream& s) const { return s.fit_done.load(std::memory_order_relaxed); }

private:
  PipelineContext& ctx_;
};

} // namespace motiontrack::live
