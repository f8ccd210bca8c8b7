#include "net/client.h"

#include <chrono>
#include <random>
#include <thread>

#include <unistd.h>

#include "net/topics.h"
#include "net/wire_convert.h"

namespace motiontrack::net {

struct Client::Entities {
  dds_entity_t participant = 0;
  dds_entity_t frames = 0, status = 0, commands = 0, replies = 0;
  dds_entity_t frames_waitset = 0; // wakes frames() as soon as a sample arrives
};

namespace {
std::string make_client_id() {
  std::random_device rd;
  return "client-" + std::to_string(::getpid()) + "-" + std::to_string(rd() % 1000000);
}
} // namespace

Client::Client(Participant& p, const QosParams& qos, const std::string& stream_filter)
    : e_(std::make_unique<Entities>()), client_id_(make_client_id()),
      stream_filter_(stream_filter) {
  const dds_entity_t frames = create_topic(p.handle(), TopicKind::Frames);
  const dds_entity_t status = create_topic(p.handle(), TopicKind::Status);
  Qos tq;
  track_qos(tq.q, qos);
  // A reader keeps more than one frame per stream, so that a client reading
  // in bursts still sees every frame of a reliable stream in order.
  dds_qset_history(tq.q, DDS_HISTORY_KEEP_LAST, std::max(qos.track_history, 256));
  e_->frames =
      check(dds_create_reader(p.handle(), frames, tq.q, nullptr), "create FrameTracks reader");
  // frames() sleeps on this until a sample is there (the read condition is
  // the reader's child and goes with it).
  e_->frames_waitset = check(dds_create_waitset(p.handle()), "create FrameTracks waitset");
  const dds_entity_t has_data =
      check(dds_create_readcondition(e_->frames, DDS_ANY_STATE), "create FrameTracks condition");
  check(dds_waitset_attach(e_->frames_waitset, has_data, 0), "attach FrameTracks condition");
  Qos sq;
  status_qos(sq.q, qos);
  e_->status =
      check(dds_create_reader(p.handle(), status, sq.q, nullptr), "create StreamStatus reader");
  // The command side is made on the first call(): a client that only
  // watches (a viewer under DDS Security, whose permissions grant no
  // Command writer) never asks DDS for it.
  e_->participant = p.handle();
}

void Client::open_commands() {
  if (e_->commands)
    return;
  Qos cq;
  command_qos(cq.q);
  e_->commands =
      check(dds_create_writer(e_->participant, create_topic(e_->participant, TopicKind::Commands),
                              cq.q, nullptr),
            "create Command writer");
  e_->replies =
      check(dds_create_reader(e_->participant, create_topic(e_->participant, TopicKind::Replies),
                              cq.q, nullptr),
            "create CommandReply reader");
}

Client::~Client() {
  for (dds_entity_t e : {e_->frames_waitset, e_->frames, e_->status, e_->commands, e_->replies})
    if (e)
      dds_delete(e);
}

std::vector<StatusData> Client::streams(double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    void* samples[64] = {nullptr};
    dds_sample_info_t infos[64];
    const int n = dds_take(e_->status, samples, infos, 64, 64);
    for (int i = 0; i < n; ++i) {
      const auto* w = static_cast<const motiontrack_wire_StreamStatus*>(samples[i]);
      if (!infos[i].valid_data) {
        // No writer left for this stream (its server died or went away;
        // only the key is valid): say so, unless it had already ended.
        auto it = status_.find(wire::str(w->stream_id));
        if (infos[i].instance_state != DDS_IST_ALIVE && it != status_.end() &&
            it->second.state != "ended" && it->second.state != "failed") {
          it->second.state = "server lost";
          it->second.measured_fps = 0;
        }
        continue;
      }
      StatusData s;
      s.stream_id = wire::str(w->stream_id);
      s.uri = wire::str(w->uri);
      s.kind = wire::str(w->kind);
      s.width = w->width;
      s.height = w->height;
      s.fps = w->fps;
      s.measured_fps = w->measured_fps;
      s.state = wire::str(w->state);
      s.captured = w->captured;
      s.processed = w->processed;
      s.dropped = w->dropped;
      s.skipped = w->skipped;
      s.reconnects = w->reconnects;
      s.targets = w->targets;
      s.last_error = wire::str(w->last_error);
      status_[s.stream_id] = s;
    }
    if (n > 0)
      dds_return_loan(e_->status, samples, n);
    if (!status_.empty() || std::chrono::steady_clock::now() >= until)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::vector<StatusData> out;
  for (const auto& [id, s] : status_)
    out.push_back(s);
  return out;
}

std::vector<FrameData> Client::frames(double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::vector<FrameData> out;
  for (;;) {
    void* samples[64] = {nullptr};
    dds_sample_info_t infos[64];
    const int n = dds_take(e_->frames, samples, infos, 64, 64);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data)
        continue;
      const auto* w = static_cast<const motiontrack_wire_FrameTracks*>(samples[i]);
      if (!stream_filter_.empty() && wire::str(w->stream_id) != stream_filter_)
        continue;
      FrameData f = wire::from_wire(*w);
      out.push_back(std::move(f));
    }
    if (n > 0)
      dds_return_loan(e_->frames, samples, n);
    const auto left = until - std::chrono::steady_clock::now();
    if (!out.empty() || left <= std::chrono::steady_clock::duration::zero())
      return out;
    // Sleep until a sample arrives (or the time is up), not for a fixed tick.
    dds_waitset_wait(e_->frames_waitset, nullptr, 0,
                     std::chrono::duration_cast<std::chrono::nanoseconds>(left).count());
  }
}

std::optional<ReplyData> Client::call(CommandData c, double timeout_s) {
  open_commands();
  c.client_id = client_id_;
  c.request_id = next_request_++;
  motiontrack_wire_Command w{};
  w.client_id = wire::cstr(c.client_id);
  w.request_id = c.request_id;
  w.kind = motiontrack_wire_CommandKind(c.kind);
  w.stream_id = wire::cstr(c.stream_id);
  w.box = wire::to_wire(c.box);
  w.label = wire::cstr(c.label);
  w.track_id = c.track_id;
  // The command servers may not be matched yet right after start-up. The
  // first call waits for at least one, and for the number matched to hold
  // still for 200 ms, so that with several servers on the domain the one
  // that has the stream is not missed (commands are volatile: a server
  // matched after the write never sees it).
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  uint32_t last = UINT32_MAX;
  auto stable_since = std::chrono::steady_clock::now();
  for (;;) {
    dds_publication_matched_status_t m{};
    dds_get_publication_matched_status(e_->commands, &m);
    // Each server's reply writer must know our reply reader too, or its
    // reply is written before it is matched and lost.
    dds_subscription_matched_status_t r{};
    dds_get_subscription_matched_status(e_->replies, &r);
    const auto now = std::chrono::steady_clock::now();
    if (m.current_count != last)
      last = m.current_count, stable_since = now;
    if (m.current_count > 0 && r.current_count >= m.current_count &&
        (!first_call_ || now - stable_since >= std::chrono::milliseconds(200)))
      break;
    if (now >= until)
      return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  first_call_ = false;
  check(dds_write(e_->commands, &w), "write Command");
  // Every server on the domain answers. One that does not have the stream
  // says so (has_stream false), so such a refusal is held back briefly in
  // case the server that has the stream answers; that server's answer,
  // yes or no, is taken at once.
  std::optional<ReplyData> refusal;
  std::chrono::steady_clock::time_point refusal_until{};
  while (std::chrono::steady_clock::now() < until) {
    if (refusal && std::chrono::steady_clock::now() >= refusal_until)
      return refusal;
    void* samples[16] = {nullptr};
    dds_sample_info_t infos[16];
    const int n = dds_take(e_->replies, samples, infos, 16, 16);
    std::optional<ReplyData> mine;
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data)
        continue;
      const auto* r = static_cast<const motiontrack_wire_CommandReply*>(samples[i]);
      if (wire::str(r->client_id) != client_id_ || r->request_id != c.request_id)
        continue; // another client's, or an old one
      ReplyData d;
      d.client_id = client_id_;
      d.request_id = r->request_id;
      d.ok = r->ok;
      d.has_stream = r->has_stream;
      d.error = wire::str(r->error);
      d.track_id = r->track_id;
      for (uint32_t k = 0; k < r->targets._length; ++k)
        d.targets.push_back(wire::from_wire(r->targets._buffer[k]));
      // Several replies may come in one take: keep the one from a server
      // that has the stream over an "unknown stream".
      if (!mine || (!mine->has_stream && d.has_stream))
        mine = std::move(d);
    }
    if (n > 0)
      dds_return_loan(e_->replies, samples, n);
    if (mine && (mine->ok || mine->has_stream))
      return mine;
    if (mine && !refusal) {
      refusal = std::move(mine);
      refusal_until = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return refusal;
}

bool Client::server_alive() {
  dds_liveliness_changed_status_t s{};
  dds_get_liveliness_changed_status(e_->frames, &s);
  return s.alive_count > 0;
}

} // namespace motiontrack::net

namespace motiontrack::net {

struct FrameListener::Entities {
  dds_entity_t reader = 0;
};

namespace {
void on_data_available(dds_entity_t reader, void* arg) {
  auto* self = static_cast<FrameListener*>(arg);
  void* samples[16] = {nullptr};
  dds_sample_info_t infos[16];
  const int n = dds_take(reader, samples, infos, 16, 16);
  for (int i = 0; i < n; ++i)
    if (infos[i].valid_data)
      self->deliver(wire::from_wire(*static_cast<const motiontrack_wire_FrameTracks*>(samples[i])));
  if (n > 0)
    dds_return_loan(reader, samples, n);
}
} // namespace

FrameListener::FrameListener(Participant& p, const QosParams& qos, Callback callback)
    : e_(std::make_unique<Entities>()), callback_(std::move(callback)) {
  const dds_entity_t frames = create_topic(p.handle(), TopicKind::Frames);
  Qos tq;
  track_qos(tq.q, qos);
  dds_listener_t* l = dds_create_listener(this);
  dds_lset_data_available(l, &on_data_available);
  e_->reader = dds_create_reader(p.handle(), frames, tq.q, l);
  dds_delete_listener(l); // the reader keeps its own copy
  check(e_->reader, "create FrameTracks reader with a listener");
}

FrameListener::~FrameListener() {
  dds_delete(e_->reader);
}

} // namespace motiontrack::net
