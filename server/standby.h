// A standby for cameras that must not go dark.
//
// A stream configured with `standby: true` is not opened at start. Its
// server follows the stream's FrameTracks as another server (the primary)
// publishes them, and so knows every target's box, id and label, without
// decoding the camera. When no frame of the primary has come for
// takeover_after_s (its liveliness lease), the standby adds the stream to
// its own pipeline with the primary's last boxes as its targets, under
// their ids, and publishes it under the same stream id through writers of
// a lower ownership strength. Readers own each stream's samples
// exclusively (net/topics.h), so a primary that comes back is read again at
// once, and the standby, which sees the primary's frames again, hands the
// stream back (removes it from its pipeline) and follows as before.
//
// A primary never seen since the standby started (both hosts restarted
// after an outage, and the primary's did not come back) is taken over too,
// once the lease and a discovery grace have passed: a camera that must not
// go dark is opened with the standby entry's own targets, since nobody
// published any. A primary that then appears gets it back as above.
//
// Targets an operator added on the standby while it had the stream are not
// the primary's: at the hand-back they are sent to the primary as
// add-target commands (at their last boxes, with their labels; the primary
// gives them ids of its own), and each is logged with its fate.
//
// Threading: frames arrive on a DDS listener thread; the decisions are
// taken on this object's own thread, every 100 ms.
#pragma once

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "net/client.h"
#include "net/participant.h"
#include "pipeline/live/live_pipeline.h"

namespace motiontrack {

class Standby {
public:
  Standby(net::Participant& participant, const net::QosParams& qos, LivePipeline& pipeline,
          std::vector<StreamParams> streams, double takeover_after_s);
  ~Standby();
  Standby(const Standby&) = delete;
  Standby& operator=(const Standby&) = delete;

  // Whether this server is publishing the stream now (it took it over).
  bool active(const std::string& stream_id) const;
  uint64_t takeovers() const { return takeovers_.load(); }
  uint64_t handbacks() const { return handbacks_.load(); }

private:
  using Clock = std::chrono::steady_clock;
  struct Watched {
    StreamParams params;
    std::vector<InitialTarget> configured; // the entry's own: for a primary never seen
    std::vector<InitialTarget> last;       // the primary's last frame's targets
    Clock::time_point last_seen{};
    bool seen = false, active = false;
    Clock::time_point active_since{};
    Clock::time_point next_try{}; // after a refused take-over: not every 100 ms
  };

  void on_frame(const net::FrameData& f);
  void run();
  bool due(const Watched& w, Clock::time_point now) const;
  void take_over(Watched& w, Clock::time_point now);
  std::vector<TrackRecord> hand_back(Watched& w);
  void give_to_primary(const std::string& stream, const std::vector<TrackRecord>& targets);

  net::Participant& participant_;
  LivePipeline& pipeline_;
  std::unique_ptr<net::CommandCaller> primary_; // made at the first hand-over; this thread's
  const std::chrono::duration<double> takeover_after_;
  const Clock::time_point started_ = Clock::now();
  mutable std::mutex mu_;
  std::map<std::string, Watched> watched_;
  std::atomic<uint64_t> takeovers_{0}, handbacks_{0};
  std::atomic<bool> stop_{false};
  std::unique_ptr<net::FrameListener> listener_; // after the map its callback writes
  std::thread thread_;
};

} // namespace motiontrack
