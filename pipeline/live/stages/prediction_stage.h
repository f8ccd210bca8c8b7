// The prediction stage: the tracker's begin_frame with the homography
// stage's estimate, and plan_frame (every target's Kalman prediction,
// adaptive region and request, the other targets' predictions shared);
// then one detection job per target for the worker pool, and on a stream
// with automatic targets, on its cadence (or after a track was lost), one
// job for the object detector on the whole frame.
//
// Reads: the `fitted` ring; writes: the packet's ids and requests, the
// stream's tracker and in_flight; sets `busy` until the update stage has
// finished the frame.
// Waits (per stream): update(k−1) (`busy`): one frame per stream is between
// prediction and update at a time, so the tracker is never touched by two
// stages at once.
// Threading: one thread serves every stream.
#pragma once

#include "pipeline/live/live_stream.h"

namespace motiontrack::live {

class PredictionStage {
public:
  explicit PredictionStage(PipelineContext& ctx) : ctx_(ctx) {}
  bool process(LiveStream& s);
  bool done(const LiveStream& s) const { return s.predict_done.load(std::memory_order_relaxed); }

private:
  PipelineContext& ctx_;
};

} // namespace motiontrack::live
