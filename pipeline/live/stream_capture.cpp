#include "pipeline/live/stream_capture.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace motiontrack {

StreamCapture::StreamCapture(const StreamParams& params, Deliver deliver, OnState on_state,
                             OnSkip on_skip)
    : params_(params), kind_(resolve_kind(params.source)), deliver_(std::move(deliver)),
      on_state_(std::move(on_state)), on_skip_(std::move(on_skip)),
      source_(FrameSource::create(params.source)), rng_(std::hash<std::string>{}(params.id)) {}

StreamCapture::~StreamCapture() {
  request_stop();
  join();
}

void StreamCapture::start() {
  thread_ = std::thread([this] { run(); });
}

void StreamCapture::join() {
  // stop() and the retiring of a removed stream may both join it.
  std::lock_guard lock(join_mu_);
  if (thread_.joinable())
    thread_.join();
}

bool StreamCapture::sleep_interruptible(double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (stop_.load(std::memory_order_relaxed))
      return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

double StreamCapture::next_delay(int attempt) {
  const ReconnectParams& r = params_.reconnect;
  const double base = std::min(r.max_s, r.initial_s * std::pow(r.factor, attempt));
  std::uniform_real_distribution<double> jitter(1 - r.jitter, 1 + r.jitter);
  return base * jitter(rng_);
}

void StreamCapture::run() {
  const bool network = kind_ == SourceKind::Rtsp || kind_ == SourceKind::V4l2;
  const int64_t stream_start_ns = steady_now_ns();
  int attempt = 0;
  bool ever_opened = false;
  on_state_(StreamState::Connecting, {});
  while (!stop_.load(std::memory_order_relaxed)) {
    std::string error;
    if (!source_->open(error)) {
      // A recorded source that is not there will not appear by retrying.
      const int max = params_.reconnect.max_attempts;
      if (!network || (max > 0 && attempt >= max)) {
        source_->close();
        finish(StreamState::Failed, error);
        return;
      }
      on_state_(ever_opened ? StreamState::Reconnecting : StreamState::Connecting, error);
      if (!sleep_interruptible(next_delay(attempt++)))
        break;
      continue;
    }
    if (!ever_opened)
      info_ = source_->info();
    if (ever_opened)
      reconnects_.fetch_add(1, std::memory_order_relaxed);
    ever_opened = true;
    attempt = 0;
    on_state_(StreamState::Live, {});
    // The size this opening says its frames have (it may differ after a
    // reconnect); a source that delivers another size reallocates.
    const cv::Size frame_size = source_->info().size;
    ReadStatus status = ReadStatus::Ok;
    while (!stop_.load(std::memory_order_relaxed)) {
      CapturedFrame f;
      if (frame_size.area() > 0)
        f.bgr = pool_.acquire(frame_size, CV_8UC3);
      status = source_->read(f, error);
      if (status == ReadStatus::Skipped) {
        on_skip_(error);
        continue;
      }
      if (status != ReadStatus::Ok)
        break;
      if (network) // the wall clock since the stream started: gaps stay gaps across reconnects
        f.media_s = double(f.capture_ns - stream_start_ns) * 1e-9;
      deliver_(std::move(f));
    }
    source_->close();
    if (stop_.load(std::memory_order_relaxed))
      break;
    if (status == ReadStatus::End && !network) {
      finish(StreamState::Ended, {});
      return;
    }
    // A file read again would fail at the same frame: it fails now.
    if (status == ReadStatus::Error && !network) {
      finish(StreamState::Failed, error);
      return;
    }
    // A lost live source: try again after a delay.
    on_state_(StreamState::Reconnecting, error);
    if (!sleep_interruptible(next_delay(attempt++)))
      break;
  }
  source_->close();
  finish(StreamState::Ended, "stopped"); // the loop ends only when asked to stop
}

void StreamCapture::finish(StreamState final_state, const std::string& error) {
  // finished_ before the state callback: the callback wakes the pipeline's
  // flow stage, which must then see the capture finished, or it sleeps on
  // a doorbell that nobody rings again (a stream that ended would hang the
  // pipeline's drain).
  finished_.store(true, std::memory_order_release);
  on_state_(final_state, error);
}

} // namespace motiontrack
