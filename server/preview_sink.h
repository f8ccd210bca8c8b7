// Publishes the Preview topic: a downscaled JPEG of each stream's frames,
// at most preview.fps per stream, and only while some reader is matched to
// that stream's topic (a viewer is watching it).
//
// The publish stage hands frames over without waiting: on_frame() only
// checks the rate and the reader count and leaves the frame (shared, not
// copied) in a one-slot mailbox per stream; a thread of its own resizes,
// encodes and writes. A picture not yet encoded when the stream's next one
// is due is replaced (counted), so a slow encoder costs pictures, never
// the pipeline's time.
#pragma once

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "net/preview.h"
#include "pipeline/live/live_types.h"
#include "server/config.h"

namespace motiontrack {

class PreviewSink final : public TrackSink {
public:
  PreviewSink(std::shared_ptr<net::PreviewPublisher> publisher, const PreviewConfig& config);
  ~PreviewSink() override;
  std::string name() const override { return "preview"; }
  void on_frame(const FrameTracks& frame) override;
  // Its pending picture dropped, and its writer deleted once no picture of
  // it is being published (a camera added and removed over and over keeps
  // no writer).
  void on_stream_removed(const std::string& stream_id) override;
  void stop(); // drains nothing: pending pictures are dropped

  struct Counters {
    uint64_t published = 0, replaced = 0;
    double encode_ms_mean = 0;
  };
  Counters counters() const;

private:
  struct Job {
    int64_t seq = 0, capture_ns = 0;
    cv::Mat frame;
  };
  void run();
  void encode_and_publish(const std::string& stream_id, const Job& job);

  std::shared_ptr<net::PreviewPublisher> pub_;
  PreviewConfig cfg_;
  int64_t period_ns_;
  std::map<std::string, int64_t> next_due_ns_; // publish stage only

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, Job> pending_; // one slot per stream
  std::string publishing_;             // the stream being encoded and published now
  bool stopping_ = false;
  std::atomic<uint64_t> published_{0}, replaced_{0}, encode_ns_{0};
  std::thread thread_;
};

} // namespace motiontrack
