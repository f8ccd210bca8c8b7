// Wires the live pipeline to the DDS layer: a TrackSink that publishes
// every frame's tracks, the camera motion and each stream's status, and
// the control topic's handler, which calls the pipeline's runtime API.
// (server/ is where pipeline and net meet; neither knows the other.)
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "net/command_server.h"
#include "net/publisher.h"
#include "pipeline/live/live_pipeline.h"
#include "server/config.h"
#include "server/runtime_streams.h"

namespace motiontrack {

net::FrameData to_net(const FrameTracks& f);
// COCO-style run-length encoding of a CV_8U mask: counts of alternating 0
// and non-0 pixels in column-major order, starting with zeros.
std::vector<uint32_t> rle_encode(const cv::Mat& mask);
cv::Mat rle_decode(const std::vector<uint32_t>& counts, int width, int height);
net::StatusData to_net(const StreamStatus& s);

class DdsTrackSink final : public TrackSink {
public:
  // `publishes`: which streams go through this publisher (none given: all).
  explicit DdsTrackSink(std::shared_ptr<net::Publisher> publisher,
                        std::function<bool(const std::string&)> publishes = {})
      : pub_(std::move(publisher)), publishes_(std::move(publishes)) {}
  std::string name() const override { return "dds"; }
  void on_frame(const FrameTracks& f) override;
  void on_status(const StreamStatus& s) override;
  // Disposes the stream's status and its last tracks' instances.
  void on_stream_removed(const std::string& stream_id) override;

private:
  bool mine(const std::string& stream) const { return !publishes_ || publishes_(stream); }
  std::shared_ptr<net::Publisher> pub_;
  std::function<bool(const std::string&)> publishes_;
  std::map<std::string, std::vector<int32_t>> last_tracks_; // publish thread only
};

// What a command acts on: the pipeline, and for the cameras at runtime
// the server's name and its state file.
struct CommandTarget {
  LivePipeline& pipeline;
  std::string server_name;
  RuntimeStreams* streams = nullptr; // nullptr: add-stream and remove-stream are refused
  std::string base_dir;              // what a relative path in an added entry is relative to
};

// Answers Command samples through the pipeline; every refusal carries the
// pipeline's message (unknown stream, box outside the frame, NaN, limits;
// for add-stream, the config's own message for the entry). Target commands
// and remove-stream are answered later, once their stream has carried them
// out: the answer is then polled (net/command_server.h).
net::Answer handle_command(CommandTarget& target, const net::CommandData& c);
// Targets only (no runtime streams).
net::Answer handle_command(LivePipeline& pipeline, const net::CommandData& c);

} // namespace motiontrack
