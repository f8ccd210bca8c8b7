#include "web/viewer.h"

namespace motiontrack::web {

Viewer::Viewer(Send send, int queue_limit)
    : send_(std::move(send)), queue_limit_(size_t(queue_limit)) {
  thread_ = std::thread([this] { run(); });
}

Viewer::~Viewer() {
  stop();
}

void Viewer::stop() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable())
    thread_.join();
}

void Viewer::post_text(Message m) {
  {
    std::lock_guard lock(mu_);
    if (texts_.size() >= queue_limit_) {
      texts_.pop_front(); // drop the oldest: the page wants the newest tracks
      ++counters_.texts_dropped;
    }
    texts_.push_back(std::move(m));
  }
  cv_.notify_one();
}

void Viewer::post_picture(const std::string& stream, Message tracks, Message picture) {
  {
    std::lock_guard lock(mu_);
    auto& slot = pictures_[stream];
    if (slot.second)
      ++counters_.pictures_replaced;
    slot = {std::move(tracks), std::move(picture)};
  }
  cv_.notify_one();
}

void Viewer::post_status(Message m) {
  {
    std::lock_guard lock(mu_);
    status_ = std::move(m);
  }
  cv_.notify_one();
}

void Viewer::set_streams(std::set<std::string> streams, bool all_tracks) {
  all_tracks_.store(all_tracks, std::memory_order_relaxed);
  std::lock_guard lock(mu_);
  streams_ = std::move(streams);
  for (auto it = pictures_.begin(); it != pictures_.end();)
    it = streams_.count(it->first) ? std::next(it) : pictures_.erase(it);
}

bool Viewer::wants(const std::string& stream) const {
  std::lock_guard lock(mu_);
  return streams_.count(stream) > 0;
}

std::set<std::string> Viewer::streams() const {
  std::lock_guard lock(mu_);
  return streams_;
}

Viewer::Counters Viewer::counters() const {
  std::lock_guard lock(mu_);
  return counters_;
}

void Viewer::run() {
  std::unique_lock lock(mu_);
  for (;;) {
    cv_.wait(lock, [&] { return stopping_ || !texts_.empty() || !pictures_.empty() || status_; });
    if (stopping_)
      return;
    // Take everything waiting, then write without the lock held.
    std::deque<Message> texts;
    texts.swap(texts_);
    std::map<std::string, std::pair<Message, Message>> pictures;
    pictures.swap(pictures_);
    Message status = std::move(status_);
    status_.reset();
    lock.unlock();
    bool ok = true;
    // Every text message counts, a picture's tracks and the status too.
    uint64_t texts_sent = 0;
    if (status)
      ok = send_(false, *status), ++texts_sent;
    for (const auto& t : texts)
      ok = ok && send_(false, *t), ++texts_sent;
    for (const auto& [stream, p] : pictures) {
      if (p.first)
        ok = ok && send_(false, *p.first), ++texts_sent;
      ok = ok && send_(true, *p.second);
    }
    lock.lock();
    counters_.texts_sent += texts_sent;
    counters_.pictures_sent += pictures.size();
    if (!ok)
      stopping_ = true; // the socket is gone; the close handler cleans up
  }
}

} // namespace motiontrack::web
