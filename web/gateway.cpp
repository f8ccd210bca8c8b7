#include "web/gateway.h"

#include <algorithm>
#include <chrono>

#include "web/json_codec.h"

namespace motiontrack::web {

Gateway::Gateway(const GatewayConfig& config)
    : cfg_(config),
      participant_(config.dds_config, uint32_t(config.dds_domain), config.dds_security) {
  status_reader_ = std::make_unique<net::StatusReader>(participant_);
  status_thread_ = std::thread([this] { run_status(); });
  frames_listener_ = std::make_unique<net::FrameListener>(
      participant_, net::QosParams{}, [this](const net::FrameData& f) { on_frame(f); });
}

Gateway::~Gateway() {
  frames_listener_.reset(); // no more frames
  std::map<std::string, PreviewRef> previews;
  {
    std::lock_guard lock(previews_mu_);
    previews.swap(previews_);
  }
  previews.clear(); // no more pictures (each waits for a delivery in progress)
  {
    std::lock_guard lock(stop_mu_);
    stopping_ = true;
  }
  stop_cv_.notify_all();
  status_thread_.join();
}

std::vector<net::StatusData> Gateway::streams() const {
  std::lock_guard lock(status_mu_);
  return status_;
}

std::optional<net::ReplyData> Gateway::command(net::CommandData c) {
  std::lock_guard lock(command_mu_);
  // Made on the first command: a gateway whose DDS identity may only read
  // (a viewer's) still shows every stream, and says why it cannot command.
  if (!commands_) {
    try {
      commands_ = std::make_unique<net::CommandCaller>(participant_);
    } catch (const std::exception& e) {
      net::ReplyData refused;
      refused.ok = false;
      refused.has_stream = true;
      refused.error = std::string("this gateway may not send commands: ") + e.what();
      return refused;
    }
  }
  return commands_->call(std::move(c), cfg_.command_timeout_s);
}

void Gateway::run_status() {
  std::unique_lock lock(stop_mu_);
  while (!stopping_) {
    lock.unlock();
    std::vector<net::StatusData> s = status_reader_->streams(0);
    std::sort(s.begin(), s.end(),
              [](const auto& a, const auto& b) { return a.stream_id < b.stream_id; });
    const Message msg = std::make_shared<const std::string>(status_message(s));
    {
      std::lock_guard sl(status_mu_);
      status_ = std::move(s);
    }
    {
      std::lock_guard vl(viewers_mu_);
      for (const auto& v : viewers_)
        v->post_status(msg);
    }
    lock.lock();
    stop_cv_.wait_for(lock, std::chrono::duration<double>(cfg_.status_interval_s),
                      [&] { return stopping_; });
  }
}

std::shared_ptr<Viewer> Gateway::add_viewer(Viewer::Send send) {
  auto v = std::make_shared<Viewer>(std::move(send), cfg_.viewer_queue);
  std::string status;
  {
    std::lock_guard sl(status_mu_);
    status = status_message(status_);
  }
  v->post_status(std::make_shared<const std::string>(std::move(status)));
  std::lock_guard lock(viewers_mu_);
  viewers_.push_back(v);
  return v;
}

void Gateway::remove_viewer(const std::shared_ptr<Viewer>& v) {
  v->stop();
  {
    std::lock_guard lock(viewers_mu_);
    viewers_.erase(std::remove(viewers_.begin(), viewers_.end(), v), viewers_.end());
    const Viewer::Counters vc = v->counters();
    departed_.pictures_sent += vc.pictures_sent;
    departed_.pictures_replaced += vc.pictures_replaced;
    departed_.texts_sent += vc.texts_sent;
    departed_.texts_dropped += vc.texts_dropped;
  }
  retain_previews({}, v->streams());
}

int Gateway::viewers() const {
  std::lock_guard lock(viewers_mu_);
  return int(viewers_.size());
}

void Gateway::subscribe(const std::shared_ptr<Viewer>& v, std::set<std::string> streams,
                        bool all_tracks) {
  const std::set<std::string> before = v->streams();
  std::set<std::string> add, drop;
  std::set_difference(streams.begin(), streams.end(), before.begin(), before.end(),
                      std::inserter(add, add.end()));
  std::set_difference(before.begin(), before.end(), streams.begin(), streams.end(),
                      std::inserter(drop, drop.end()));
  v->set_streams(std::move(streams), all_tracks);
  retain_previews(add, drop);
}

// A Preview reader per stream while anyone watches it: its match is what
// makes the server encode that stream. Readers are created and deleted
// with no lock held: deleting one waits for its listener, which may be in
// on_preview() waiting for viewers_mu_.
void Gateway::retain_previews(const std::set<std::string>& add, const std::set<std::string>& drop) {
  std::vector<std::unique_ptr<net::PreviewSubscription>> gone;
  std::vector<std::string> create;
  {
    std::lock_guard lock(previews_mu_);
    for (const auto& id : add)
      if (previews_[id].viewers++ == 0)
        create.push_back(id);
    for (const auto& id : drop) {
      auto it = previews_.find(id);
      if (it == previews_.end())
        continue;
      if (--it->second.viewers <= 0) {
        gone.push_back(std::move(it->second.sub));
        previews_.erase(it);
      }
    }
  }
  gone.clear();
  for (const auto& id : create) {
    std::unique_ptr<net::PreviewSubscription> sub;
    try {
      sub = std::make_unique<net::PreviewSubscription>(
          participant_, id, [this](net::PreviewData&& p) { on_preview(std::move(p)); });
    } catch (const std::exception&) {
      // DDS refused the reader (a name it cannot take, resources): this
      // viewer gets no pictures of that stream; nothing else is affected.
      std::lock_guard lock(previews_mu_);
      previews_.erase(id);
      continue;
    }
    std::lock_guard lock(previews_mu_);
    auto it = previews_.find(id);
    if (it != previews_.end() && !it->second.sub)
      it->second.sub = std::move(sub);
    // else: every viewer left meanwhile; sub is deleted here, lock held —
    // a fresh reader that no stream delivered to yet, so nothing to wait for.
  }
}

void Gateway::on_frame(const net::FrameData& f) {
  frames_.fetch_add(1, std::memory_order_relaxed);
  {
    std::lock_guard lock(viewers_mu_);
    if (std::none_of(viewers_.begin(), viewers_.end(),
                     [&](const auto& v) { return v->wants(f.stream_id); }))
      return; // nobody watches this stream: no JSON to make
  }
  const Message msg = std::make_shared<const std::string>(tracks_message(f));
  {
    std::lock_guard lock(recent_mu_);
    auto& recent = recent_[f.stream_id];
    recent[f.frame_seq] = msg;
    while (recent.size() > 64) // 2.5 s at 25 fps: far more than a picture takes
      recent.erase(recent.begin());
  }
  std::lock_guard lock(viewers_mu_);
  for (const auto& v : viewers_)
    if (v->all_tracks() && v->wants(f.stream_id))
      v->post_text(msg);
}

void Gateway::on_preview(net::PreviewData&& p) {
  pictures_.fetch_add(1, std::memory_order_relaxed);
  const Message picture = std::make_shared<const std::string>(preview_message(p));
  Message tracks;
  {
    std::lock_guard lock(recent_mu_);
    auto& recent = recent_[p.stream_id];
    const auto it = recent.find(p.frame_seq);
    if (it != recent.end())
      tracks = it->second;
  }
  std::lock_guard lock(viewers_mu_);
  for (const auto& v : viewers_)
    if (v->wants(p.stream_id))
      v->post_picture(p.stream_id, v->all_tracks() ? nullptr : tracks, picture);
}

Gateway::Counters Gateway::counters() const {
  Counters c;
  c.frames = frames_.load(std::memory_order_relaxed);
  c.pictures = pictures_.load(std::memory_order_relaxed);
  std::lock_guard lock(viewers_mu_);
  c.pictures_sent = departed_.pictures_sent;
  c.pictures_replaced = departed_.pictures_replaced;
  c.texts_sent = departed_.texts_sent;
  c.texts_dropped = departed_.texts_dropped;
  for (const auto& v : viewers_) {
    const Viewer::Counters vc = v->counters();
    c.pictures_sent += vc.pictures_sent;
    c.pictures_replaced += vc.pictures_replaced;
    c.texts_sent += vc.texts_sent;
    c.texts_dropped += vc.texts_dropped;
  }
  return c;
}

} // namespace motiontrack::web
