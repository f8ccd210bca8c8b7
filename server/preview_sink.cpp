#include "server/preview_sink.h"

#include <algorithm>
#include <chrono>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace motiontrack {

namespace {
int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
} // namespace

PreviewSink::PreviewSink(std::shared_ptr<net::PreviewPublisher> publisher,
                         const PreviewConfig& config)
    : pub_(std::move(publisher)), cfg_(config), period_ns_(int64_t(1e9 / config.fps)) {
  thread_ = std::thread([this] { run(); });
}

PreviewSink::~PreviewSink() {
  stop();
}

void PreviewSink::stop() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
    pending_.clear();
  }
  cv_.notify_all();
  if (thread_.joinable())
    thread_.join();
}

void PreviewSink::on_frame(const FrameTracks& f) {
  if (f.frame.empty())
    return;
  // The rate, on capture times: a 25 fps source at 10 fps gives pictures
  // 2, 3, 2, 3... frames apart, 10 a second on average.
  int64_t& due = next_due_ns_.try_emplace(f.stream_id, f.capture_ns).first->second;
  if (f.capture_ns < due)
    return;
  due = std::max(due + period_ns_, f.capture_ns - period_ns_);
  if (pub_->readers(f.stream_id) == 0)
    return; // nobody watches this stream: no picture, no cost
  {
    std::lock_guard lock(mu_);
    if (stopping_)
      return;
    auto [slot, fresh] = pending_.try_emplace(f.stream_id);
    if (!fresh)
      replaced_.fetch_add(1, std::memory_order_relaxed);
    slot->second = Job{f.sequence, f.capture_ns, f.frame};
  }
  cv_.notify_one();
}

void PreviewSink::run() {
  std::unique_lock lock(mu_);
  for (;;) {
    cv_.wait(lock, [&] { return stopping_ || !pending_.empty(); });
    if (stopping_)
      return;
    auto node = pending_.extract(pending_.begin());
    publishing_ = node.key();
    lock.unlock();
    encode_and_publish(node.key(), node.mapped());
    lock.lock();
    publishing_.clear();
    cv_.notify_all(); // on_stream_removed may wait for this stream
  }
}

void PreviewSink::on_stream_removed(const std::string& stream_id) {
  next_due_ns_.erase(stream_id); // the publish stage's, as on_frame's
  std::unique_lock lock(mu_);
  pending_.erase(stream_id);
  cv_.wait(lock, [&] { return stopping_ || publishing_ != stream_id; });
  pub_->forget(stream_id); // no picture of it can be published after this
}

void PreviewSink::encode_and_publish(const std::string& stream_id, const Job& job) {
  const int64_t t0 = steady_ns();
  const double scale = std::min(
      {1.0, double(cfg_.max_width) / job.frame.cols, double(cfg_.max_height) / job.frame.rows});
  cv::Mat small = job.frame;
  if (scale < 1.0)
    cv::resize(job.frame, small,
               cv::Size(std::max(1, int(job.frame.cols * scale + 0.5)),
                        std::max(1, int(job.frame.rows * scale + 0.5))),
               0, 0, cv::INTER_AREA);
  net::PreviewData p;
  p.stream_id = stream_id;
  p.frame_seq = job.seq;
  p.capture_ns = job.capture_ns;
  p.width = uint32_t(small.cols);
  p.height = uint32_t(small.rows);
  p.source_width = uint32_t(job.frame.cols);
  p.source_height = uint32_t(job.frame.rows);
  cv::imencode(".jpg", small, p.jpeg, {cv::IMWRITE_JPEG_QUALITY, cfg_.quality});
  p.publish_ns = steady_ns();
  encode_ns_.fetch_add(uint64_t(p.publish_ns - t0), std::memory_order_relaxed);
  pub_->publish(p);
  published_.fetch_add(1, std::memory_order_relaxed);
}

PreviewSink::Counters PreviewSink::counters() const {
  Counters c;
  c.published = published_.load(std::memory_order_relaxed);
  c.replaced = replaced_.load(std::memory_order_relaxed);
  if (c.published > 0)
    c.encode_ms_mean = double(encode_ns_.load(std::memory_order_relaxed)) / c.published / 1e6;
  return c;
}

} // namespace motiontrack
