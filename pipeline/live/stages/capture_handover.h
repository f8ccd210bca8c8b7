// The hand-over from a stream's capture thread to the flow stage: each
// decoded frame becomes a packet, and the stream's drop policy says what
// happens when the flow stage has not taken the last one yet. A live source
// never waits: its newest frame replaces an untaken one (the slot), or a
// full queue drops it (DropPolicy::Queue). A recorded source waits for room
// (backpressure), so that nothing of a file is dropped.
//
// Reads: the captured frame; writes: the stream's slot or `captured` ring,
// and its captured and dropped counts.
// Threading: called on the stream's own capture thread only; the flow
// stage is the ring's and the slot's one reader.
#pragma once

#include "pipeline/live/live_stream.h"

namespace motiontrack::live {

class CaptureHandover {
public:
  explicit CaptureHandover(PipelineContext& ctx) : ctx_(ctx) {}
  void deliver(LiveStream& s, CapturedFrame&& f);

private:
  PipelineContext& ctx_;
};

} // namespace motiontrack::live
