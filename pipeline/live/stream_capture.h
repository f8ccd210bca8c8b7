// The decode stage of one stream: a thread that reads its source (which
// decodes), stamps each frame, and hands it to the pipeline; it opens the
// source again after a loss, with exponential backoff and jitter.
//
// States: connecting → live → (loss) reconnecting → live …; a recorded
// source that ends → ended; a source that cannot be opened at all (a file
// that is missing), or a live one past max_attempts → failed.
//
// deliver() is the pipeline's: for a live source it never blocks (newest
// frame wins), for a recorded one it may (backpressure). on_state() is
// called on this thread at every state change.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>

#include "pipeline/common/buffer_pool.h"
#include "pipeline/live/live_types.h"
#include "pipeline/live/sources/frame_source.h"

namespace motiontrack {

class StreamCapture {
public:
  // Frames read into pooled buffers (pipeline/common/buffer_pool.h): enough for
  // every frame a stream has in flight (two per queue between stages, one in
  // each stage, the publisher's and the preview's); beyond it frames are new.
  static constexpr size_t kPooledFrames = 16;

  using Deliver = std::function<void(CapturedFrame&&)>;
  using OnState = std::function<void(StreamState, const std::string& error)>;
  using OnSkip = std::function<void(const std::string& error)>;

  StreamCapture(const StreamParams& params, Deliver deliver, OnState on_state, OnSkip on_skip);
  ~StreamCapture();

  void start();
  // Asks the thread to stop after the read in progress; join() waits.
  void request_stop() { stop_.store(true, std::memory_order_relaxed); }
  void join();
  bool finished() const { return finished_.load(std::memory_order_acquire); }

  // Valid once the source has opened (the pipeline reads them on the first
  // frame, which happens-after the open).
  SourceInfo info() const { return info_; }
  SourceKind kind() const { return kind_; }
  uint64_t reconnects() const { return reconnects_.load(std::memory_order_relaxed); }

private:
  void run();
  // The thread's last act: marks it finished, then reports the final state.
  void finish(StreamState final_state, const std::string& error);
  bool sleep_interruptible(double seconds);
  double next_delay(int attempt);

  StreamParams params_;
  SourceKind kind_;
  Deliver deliver_;
  OnState on_state_;
  OnSkip on_skip_;
  std::unique_ptr<FrameSource> source_; // this thread's only
  SourceInfo info_;
  BufferPool pool_{kPooledFrames}; // the capture thread's: frames are read into its buffers
  std::atomic<bool> stop_{false}, finished_{false};
  std::atomic<uint64_t> reconnects_{0};
  std::mt19937 rng_;
  std::mutex join_mu_;
  std::thread thread_;
};

} // namespace motiontrack
