#include "server/standby.h"

#include <algorithm>

#include <spdlog/spdlog.h>

#include "net/limits.h"

namespace motiontrack {

namespace {
// How long a new participant may take to be discovered and to deliver its
// first frame, beyond the lease, before a primary never seen counts as
// absent. Cyclone discovers a peer within about a second on a network
// profile's unicast peers; a margin for a host still starting its server.
constexpr std::chrono::seconds kDiscoveryGrace{5};
} // namespace

Standby::Standby(net::Participant& participant, const net::QosParams& qos, LivePipeline& pipeline,
                 std::vector<StreamParams> streams, double takeover_after_s)
    : participant_(participant), pipeline_(pipeline), takeover_after_(takeover_after_s) {
  for (auto& s : streams) {
    Watched w;
    w.params = std::move(s);
    w.configured = std::move(w.params.targets);
    w.params.targets.clear(); // the primary's, when it goes
    const std::string id = w.params.id;
    watched_.emplace(id, std::move(w));
  }
  // Frames of other participants only: once active, this server's own
  // frames of the stream must not look like the primary's.
  listener_ = std::make_unique<net::FrameListener>(
      participant, qos, [this](const net::FrameData& f) { on_frame(f); }, /*others_only=*/true);
  thread_ = std::thread([this] { run(); });
}

Standby::~Standby() {
  stop_.store(true);
  thread_.join();
  listener_.reset(); // no callback after this
}

bool Standby::active(const std::string& stream_id) const {
  std::lock_guard lock(mu_);
  const auto it = watched_.find(stream_id);
  return it != watched_.end() && it->second.active;
}

void Standby::on_frame(const net::FrameData& f) {
  std::lock_guard lock(mu_);
  const auto it = watched_.find(f.stream_id);
  if (it == watched_.end())
    return;
  Watched& w = it->second;
  w.last.clear();
  for (const auto& t : f.tracks) {
    if (t.state == net::TrackState::Lost || !(t.box.w > 0 && t.box.h > 0))
      continue;
    // Inside the primary's frame, as a configured target must be.
    Box b{t.box.x, t.box.y, t.box.w, t.box.h};
    b.x = std::clamp(b.x, 0.0, std::max(0.0, double(f.width) - 1));
    b.y = std::clamp(b.y, 0.0, std::max(0.0, double(f.height) - 1));
    b.w = std::min(b.w, double(f.width) - b.x);
    b.h = std::min(b.h, double(f.height) - b.y);
    if (b.w > 0 && b.h > 0)
      w.last.push_back({b, t.label, t.track_id});
  }
  w.last_seen = Clock::now();
  w.seen = true;
}

bool Standby::due(const Watched& w, Clock::time_point now) const {
  if (w.active || now < w.next_try)
    return false;
  if (w.seen)
    return now - w.last_seen > takeover_after_;
  return now - started_ > takeover_after_ + kDiscoveryGrace;
}

void Standby::take_over(Watched& w, Clock::time_point now) {
  StreamParams p = w.params;
  p.targets = w.seen ? w.last : w.configured;
  if (const std::string why = pipeline_.add_stream(p); !why.empty()) {
    spdlog::warn("standby: stream {} cannot be taken over: {} (tried again in 5 s)",
                 net::printable(p.id), why);
    w.next_try = now + std::chrono::seconds(5);
    return;
  }
  w.active = true;
  w.active_since = now;
  takeovers_.fetch_add(1);
  if (w.seen)
    spdlog::warn("standby: took over stream {} (no frame of its primary for {:.1f} s), {} "
                 "targets under their ids",
                 net::printable(p.id), takeover_after_.count(), p.targets.size());
  else
    spdlog::warn("standby: took over stream {} (its primary was not seen in the {:.1f} s since "
                 "this server started), {} configured targets",
                 net::printable(p.id), std::chrono::duration<double>(now - started_).count(),
                 p.targets.size());
}

// The stream's targets that the primary does not have: added here.
std::vector<TrackRecord> Standby::hand_back(Watched& w) {
  w.active = false;
  handbacks_.fetch_add(1);
  spdlog::info("standby: the primary of stream {} is back; handing it back",
               net::printable(w.params.id));
  std::vector<TrackRecord> mine;
  pipeline_.list_targets(w.params.id, mine);
  std::vector<TrackRecord> added;
  for (const TrackRecord& t : mine) {
    const bool primarys = std::any_of(w.last.begin(), w.last.end(),
                                      [&](const InitialTarget& p) { return p.id == t.id; });
    if (!primarys && t.result.state != TrackState::Lost)
      added.push_back(t);
  }
  return added;
}

void Standby::give_to_primary(const std::string& stream, const std::vector<TrackRecord>& targets) {
  const std::string s = net::printable(stream);
  try {
    if (!primary_)
      primary_ = std::make_unique<net::CommandCaller>(participant_);
  } catch (const std::exception& e) { // DDS Security: a server may not send commands
    for (const TrackRecord& t : targets)
      spdlog::warn("standby: stream {} target {}, added here, ends: it cannot be handed to the "
                   "primary ({})",
                   s, t.id, e.what());
    return;
  }
  for (const TrackRecord& t : targets) {
    net::CommandData c;
    c.kind = net::CommandKind::AddTarget;
    c.stream_id = stream;
    c.label = t.label;
    const Box& b = t.result.box;
    c.box = {float(b.x), float(b.y), float(b.w), float(b.h)};
    const std::optional<net::ReplyData> r = primary_->call(c, 3);
    if (r && r->ok)
      spdlog::info("standby: stream {} target {}, added here, handed to the primary as its "
                   "target {}",
                   s, t.id, r->track_id);
    else
      spdlog::warn("standby: stream {} target {}, added here, ends: the primary did not take it "
                   "({})",
                   s, t.id, r ? r->error : "no answer");
  }
}

void Standby::run() {
  while (!stop_.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::map<std::string, std::vector<TrackRecord>> to_remove; // with the targets added here
    {
      std::lock_guard lock(mu_);
      const auto now = Clock::now();
      for (auto& [id, w] : watched_) {
        if (due(w, now))
          take_over(w, now);
        else if (w.active && w.last_seen > w.active_since)
          to_remove[id] = hand_back(w);
      }
    }
    // Outside the lock: the removal waits for the stream's last frames.
    // Only then are the targets handed over, so that the primary alone has
    // the stream and answers.
    for (const auto& [id, added] : to_remove) {
      pipeline_.remove_stream(id).wait_for(std::chrono::seconds(20));
      if (!added.empty())
        give_to_primary(id, added);
    }
  }
}

} // namespace motiontrack
