// The update stage: finishes a stream's frame once every detection is in.
// The tracker's finish() per target (Kalman update or coasting), its
// end_frame() (slice hand-over, lost tracks removed), then the runtime
// API's commands (adds start on this frame, removals), the automatic
// targets' round (tracks started by the object detector's finds, tracks
// ended "left the frame" or "not seen"), the boxes the flow of frame k+2
// will exclude, and the frame's FrameTracks to the publish stage.
//
// Reads: the `detected` queue, the stream's in_flight packet and commands;
// writes: the tracker, labels, counters, StreamMotion::record(k), and
// publishes updated_upto and clears `busy` (release).
// Threading: one thread for every stream; it is also the one that decides
// that a stream is finished and answers its remaining commands.
#pragma once

#include "pipeline/live/live_stream.h"

namespace motiontrack::live {

class UpdateStage {
public:
  explicit UpdateStage(PipelineContext& ctx) : ctx_(ctx) {}
  // The stage thread's loop; returns when every stream is done.
  void run();

private:
  // A command's reply, sent once the frame it applied to is listed.
  struct Answer {
    Command command;
    bool ok = false;
    int id = 0;
    std::string error;
  };
  void update(LiveStream& s);
  void apply_commands(LiveStream& s, FramePacket& p, std::vector<EndedTrack>& ended,
                      std::vector<TrackRecord>& added, std::vector<Answer>& answers);
  // The automatic targets' round on this frame (a stream with them only):
  // on a frame the object detector looked at, starts and confirmations;
  // on every frame, the tracks that left it end.
  void run_auto_targets(LiveStream& s, const FramePacket& p, FrameTracks& out,
                        std::vector<TrackRecord>& added);
  // A frame whose every detection threw adds to the stream's run of such
  // frames; at fail_after_faulty_frames the stream is failed alone.
  void count_faulty_frame(LiveStream& s, const FramePacket& p);
  // Commands for streams that will see no more frames are answered now.
  void refuse_commands(LiveStream& s);

  PipelineContext& ctx_;
};

} // namespace motiontrack::live
