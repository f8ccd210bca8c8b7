// The optical-flow stage: for each stream's next frame, the background
// correspondences against the stream's reference (StreamMotion::correspond,
// the costly half of camera motion), with the boxes of frame k−2 excluded.
//
// Reads: the stream's capture slot or ring; writes: the packet's index,
// time, exclude and corr, and pushes it to the `flowed` ring.
// Waits (per stream): fit(k−1) (LK starts from the last H, and the
// reference may just have been handed over) and update(k−2) (its boxes).
// Threading: one thread serves every stream; process() of one stream never
// runs concurrently with itself or with HomographyStage::process() of the
// same stream's earlier frame (the fitted_upto wait).
#pragma once

#include "pipeline/live/live_stream.h"

namespace motiontrack::live {

class FlowStage {
public:
  explicit FlowStage(PipelineContext& ctx) : ctx_(ctx) {}
  // Does one frame of the stream when it can; false when it could not.
  bool process(LiveStream& s);
  bool done(const LiveStream& s) const { return s.flow_done.load(std::memory_order_relaxed); }

private:
  PipelineContext& ctx_;
};

} // namespace motiontrack::live
