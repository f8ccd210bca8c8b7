// A TrackSink for the operator's log: tracks that start and end, and each
// stream's state changes (with the reason when it is an error). Labels
// are escaped before they reach the log.
#pragma once

#include <map>
#include <mutex>
#include <set>
#include <string>

#include "pipeline/live/live_pipeline.h"

namespace motiontrack {

class LogSink final : public TrackSink {
public:
  std::string name() const override { return "log"; }
  void on_frame(const FrameTracks& f) override;
  void on_status(const StreamStatus& s) override;

private:
  std::map<std::string, std::set<int>> seen_; // publish thread only
  std::mutex mu_;                             // on_status comes from capture threads
};

} // namespace motiontrack
