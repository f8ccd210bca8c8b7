#include "net/client.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <map>
#include <random>
#include <set>
#include <thread>

#include <unistd.h>

#include "net/topics.h"
#include "net/wire_convert.h"

namespace motiontrack::net {

namespace {
std::string make_client_id() {
  std::random_device rd;
  return "client-" + std::to_string(::getpid()) + "-" + std::to_string(rd() % 1000000);
}

std::chrono::steady_clock::time_point after(double seconds) {
  return std::chrono::steady_clock::now() +
         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
             std::chrono::duration<double>(seconds));
}

using ParticipantKey = std::array<uint8_t, 16>;

// The participants owning the endpoints matched to `entity`: a writer's
// readers, or a reader's writers. At most kMaxMatched of them are looked at
// (the domain is not trusted to be small).
constexpr size_t kMaxMatched = 1024;
std::set<ParticipantKey> matched_participants(dds_entity_t entity, bool of_writer) {
  std::vector<dds_instance_handle_t> handles(kMaxMatched);
  const dds_return_t n = of_writer
                             ? dds_get_matched_subscriptions(entity, handles.data(), handles.size())
                             : dds_get_matched_publications(entity, handles.data(), handles.size());
  std::set<ParticipantKey> keys;
  for (size_t i = 0; n > 0 && i < std::min(size_t(n), handles.size()); ++i) {
    dds_builtintopic_endpoint_t* e = of_writer
                                         ? dds_get_matched_subscription_data(entity, handles[i])
                                         : dds_get_matched_publication_data(entity, handles[i]);
    if (e == nullptr)
      continue; // gone since
    ParticipantKey k;
    std::memcpy(k.data(), e->participant_key.v, k.size());
    keys.insert(k);
    dds_builtintopic_free_endpoint(e);
  }
  return keys;
}
} // namespace

// ---- StatusReader ----

struct StatusReader::Entities {
  Entity reader;
  // The StreamStatus writers matched, since when that set has held still,
  // and those that have delivered a status.
  std::vector<dds_instance_handle_t> writers;
  std::chrono::steady_clock::time_point writers_since{};
  std::set<dds_instance_handle_t> heard;
};

namespace {
// How long the set of matched status writers must hold still before a
// listing is taken as complete: servers on other hosts are discovered one
// by one, and the first status is not the last server's.
constexpr auto kDiscoverySettle = std::chrono::milliseconds(1000);

std::vector<dds_instance_handle_t> matched_writers(dds_entity_t reader) {
  std::vector<dds_instance_handle_t> handles(256);
  const dds_return_t n = dds_get_matched_publications(reader, handles.data(), handles.size());
  handles.resize(n > 0 ? std::min(size_t(n), handles.size()) : 0);
  std::sort(handles.begin(), handles.end());
  return handles;
}
} // namespace

StatusReader::StatusReader(Participant& p, const QosParams& qos)
    : e_(std::make_unique<Entities>()) {
  Qos sq;
  status_qos(sq.q, qos);
  e_->reader = Entity(check(
      dds_create_reader(p.handle(), create_topic(p.handle(), TopicKind::Status), sq.q, nullptr),
      "create StreamStatus reader"));
}

StatusReader::~StatusReader() = default;

std::vector<StatusData> StatusReader::streams(double timeout_s) {
  const auto until = after(timeout_s);
  for (;;) {
    const Taken<motiontrack_wire_StreamStatus, 64> taken(e_->reader.get());
    for (int i = 0; i < taken.size(); ++i) {
      const auto& info = taken.info(i);
      e_->heard.insert(info.publication_handle);
      if (!info.valid_data) {
        auto it = status_.find(wire::str(taken[i].stream_id));
        // No writer left for this stream (its server died or went away;
        // only the key is valid): say so, unless it had already ended.
        if (info.instance_state != DDS_IST_ALIVE && it != status_.end() &&
            it->second.state != "ended" && it->second.state != "failed") {
          it->second.state = "server lost";
          it->second.measured_fps = 0;
        }
        continue;
      }
      StatusData s = wire::from_wire(taken[i]);
      if (s.state == "removed") { // remove-stream: its server says it is gone
        status_.erase(s.stream_id);
        continue;
      }
      status_[s.stream_id] = std::move(s);
    }
    const auto now = std::chrono::steady_clock::now();
    if (std::vector<dds_instance_handle_t> w = matched_writers(e_->reader.get()); w != e_->writers)
      e_->writers = std::move(w), e_->writers_since = now;
    // Complete once the matched writers have held still for a while and
    // each has said something (or for twice as long: a server with no
    // stream says nothing).
    const bool all_heard = std::all_of(e_->writers.begin(), e_->writers.end(),
                                       [&](dds_instance_handle_t h) { return e_->heard.count(h); });
    const auto still = now - e_->writers_since;
    if ((!status_.empty() && still >= kDiscoverySettle &&
         (all_heard || still >= 2 * kDiscoverySettle)) ||
        now >= until)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::vector<StatusData> out;
  for (const auto& [id, s] : status_)
    out.push_back(s);
  return out;
}

// ---- CommandCaller ----

struct CommandCaller::Entities {
  std::string own_id; // the reply filter's argument: outlives the reader below
  Entity commands, replies;
  // When each participant with a Command reader was first seen matched: one
  // whose CommandReply writer has not matched 500 ms later is taken for a
  // reader that never answers (a recorder, a monitor), not a server.
  std::map<ParticipantKey, std::chrono::steady_clock::time_point> command_readers;
};

namespace {
// Every server's replies to every client reach every client's reader: only
// this client's are stored, so that another client's flood of commands
// (and of refusals) does not bury this one's replies.
bool reply_is_for(const void* sample, void* own_id) {
  const auto* r = static_cast<const motiontrack_wire_CommandReply*>(sample);
  return wire::str(r->client_id) == *static_cast<const std::string*>(own_id);
}
} // namespace

CommandCaller::CommandCaller(Participant& p)
    : e_(std::make_unique<Entities>()), client_id_(make_client_id()) {
  e_->own_id = client_id_;
  Qos cq;
  command_qos(cq.q);
  e_->commands = Entity(check(
      dds_create_writer(p.handle(), create_topic(p.handle(), TopicKind::Commands), cq.q, nullptr),
      "create Command writer"));
  // A topic entity of the reader's own, since the filter is the topic's.
  const dds_entity_t replies = create_topic(p.handle(), TopicKind::Replies);
  check(dds_set_topic_filter_and_arg(replies, &reply_is_for, &e_->own_id),
        "set the CommandReply filter");
  e_->replies = Entity(
      check(dds_create_reader(p.handle(), replies, cq.q, nullptr), "create CommandReply reader"));
}

CommandCaller::~CommandCaller() = default;

// Each server's reply writer must know our reply reader, or its reply is
// written before it is matched and lost. A server is a participant with a
// Command reader and a CommandReply writer; its two endpoints may be
// discovered apart, so a participant whose Command reader matched but whose
// reply writer has not waits, for 500 ms: a Command reader that never
// answers (a recorder or monitor on the domain) must not hold every call
// back until its timeout. At least one server must hear back.
bool CommandCaller::every_server_hears_back(std::chrono::steady_clock::time_point now) {
  const std::set<ParticipantKey> readers = matched_participants(e_->commands.get(), true);
  const std::set<ParticipantKey> answering = matched_participants(e_->replies.get(), false);
  auto& seen = e_->command_readers;
  for (auto it = seen.begin(); it != seen.end();)
    it = readers.count(it->first) ? std::next(it) : seen.erase(it);
  bool some_server = false;
  for (const ParticipantKey& k : readers) {
    const auto first = seen.emplace(k, now).first->second;
    if (answering.count(k))
      some_server = true;
    else if (now - first < std::chrono::milliseconds(500))
      return false; // its reply writer may still be on its way
  }
  return some_server;
}

std::optional<ReplyData> CommandCaller::call(CommandData c, double timeout_s) {
  c.client_id = client_id_;
  c.request_id = next_request_++;
  const motiontrack_wire_Command w = wire::to_wire(c);
  // The command servers may not be matched yet right after start-up. The
  // first call waits for at least one, and for the number matched to hold
  // still for 200 ms, so that with several servers on the domain the one
  // that has the stream is not missed (commands are volatile: a server
  // matched after the write never sees it).
  const auto until = after(timeout_s);
  uint32_t last = UINT32_MAX;
  auto stable_since = std::chrono::steady_clock::now();
  for (;;) {
    dds_publication_matched_status_t m{};
    dds_get_publication_matched_status(e_->commands.get(), &m);
    const auto now = std::chrono::steady_clock::now();
    if (m.current_count != last)
      last = m.current_count, stable_since = now;
    if (m.current_count > 0 && every_server_hears_back(now) &&
        (!first_call_ || now - stable_since >= std::chrono::milliseconds(200)))
      break;
    if (now >= until)
      return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  first_call_ = false;
  // Unregistered once written: each command is an instance of its own
  // (client, request), and one left registered stays in this writer's
  // history index and in every server's reader until this client goes.
  // Unregistered, each reader drops it once taken (the sample itself is
  // still delivered, in order, before the unregistration).
  check(dds_write(e_->commands.get(), &w), "write Command");
  check(dds_unregister_instance(e_->commands.get(), &w), "unregister Command");
  // Every server on the domain answers. One that does not have the stream
  // says so (has_stream false), so such a refusal is held back briefly in
  // case the server that has the stream answers; that server's answer,
  // yes or no, is taken at once.
  std::optional<ReplyData> refusal;
  std::chrono::steady_clock::time_point refusal_until{};
  while (std::chrono::steady_clock::now() < until) {
    if (refusal && std::chrono::steady_clock::now() >= refusal_until)
      return refusal;
    std::optional<ReplyData> mine;
    for (bool more = true; more;) {
      const Taken<motiontrack_wire_CommandReply, 16> taken(e_->replies.get());
      more = taken.size() == 16;
      for (int i = 0; i < taken.size(); ++i) {
        if (!taken.info(i).valid_data)
          continue;
        if (wire::str(taken[i].client_id) != client_id_ || taken[i].request_id != c.request_id)
          continue; // another client's, or an old one
        ReplyData d = wire::from_wire(taken[i]);
        // Several replies may come in one take: keep the one from a server
        // that has the stream over an "unknown stream".
        if (!mine || (!mine->has_stream && d.has_stream))
          mine = std::move(d);
      }
    }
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

// ---- Client ----

struct Client::Entities {
  Entity frames;
  Entity frames_waitset; // wakes frames() as soon as a sample arrives
};

Client::Client(Participant& p, const QosParams& qos, const std::string& stream_filter)
    : participant_(p), e_(std::make_unique<Entities>()), stream_filter_(stream_filter),
      status_(p, qos) {
  Qos tq;
  track_qos(tq.q, qos);
  // A reader keeps more than one frame per stream, so that a client reading
  // in bursts still sees every frame of a reliable stream in order.
  dds_qset_history(tq.q, DDS_HISTORY_KEEP_LAST, std::max(qos.track_history, 256));
  e_->frames = Entity(check(
      dds_create_reader(p.handle(), create_topic(p.handle(), TopicKind::Frames), tq.q, nullptr),
      "create FrameTracks reader"));
  // frames() sleeps on this until a sample is there (the read condition is
  // the reader's child and goes with it).
  e_->frames_waitset = Entity(check(dds_create_waitset(p.handle()), "create FrameTracks waitset"));
  const dds_entity_t has_data = check(dds_create_readcondition(e_->frames.get(), DDS_ANY_STATE),
                                      "create FrameTracks condition");
  check(dds_waitset_attach(e_->frames_waitset.get(), has_data, 0), "attach FrameTracks condition");
}

Client::~Client() {
  // The waitset before the reader whose condition it holds.
  e_->frames_waitset.reset();
}

std::vector<FrameData> Client::frames(double timeout_s) {
  const auto until = after(timeout_s);
  std::vector<FrameData> out;
  for (;;) {
    {
      const Taken<motiontrack_wire_FrameTracks, 64> taken(e_->frames.get());
      for (int i = 0; i < taken.size(); ++i) {
        if (!taken.info(i).valid_data)
          continue;
        if (!stream_filter_.empty() && wire::str(taken[i].stream_id) != stream_filter_)
          continue;
        out.push_back(wire::from_wire(taken[i]));
      }
    }
    const auto left = until - std::chrono::steady_clock::now();
    if (!out.empty() || left <= std::chrono::steady_clock::duration::zero())
      return out;
    // Sleep until a sample arrives (or the time is up), not for a fixed tick.
    dds_waitset_wait(e_->frames_waitset.get(), nullptr, 0,
                     std::chrono::duration_cast<std::chrono::nanoseconds>(left).count());
  }
}

std::optional<ReplyData> Client::call(CommandData c, double timeout_s) {
  if (!commands_)
    commands_ = std::make_unique<CommandCaller>(participant_);
  return commands_->call(std::move(c), timeout_s);
}

bool Client::server_alive() {
  dds_liveliness_changed_status_t s{};
  dds_get_liveliness_changed_status(e_->frames.get(), &s);
  return s.alive_count > 0;
}

// ---- FrameListener ----

struct FrameListener::Entities {
  Entity reader;
};

namespace {
void on_data_available(dds_entity_t reader, void* arg) {
  auto* self = static_cast<FrameListener*>(arg);
  const Taken<motiontrack_wire_FrameTracks, 16> taken(reader);
  for (int i = 0; i < taken.size(); ++i)
    if (taken.info(i).valid_data)
      self->deliver(wire::from_wire(taken[i]));
}
} // namespace

FrameListener::FrameListener(Participant& p, const QosParams& qos, Callback callback,
                             bool others_only)
    : e_(std::make_unique<Entities>()), callback_(std::move(callback)) {
  Qos tq;
  track_qos(tq.q, qos);
  if (others_only)
    dds_qset_ignorelocal(tq.q, DDS_IGNORELOCAL_PARTICIPANT);
  dds_listener_t* l = dds_create_listener(this);
  dds_lset_data_available(l, &on_data_available);
  const dds_entity_t reader =
      dds_create_reader(p.handle(), create_topic(p.handle(), TopicKind::Frames), tq.q, l);
  dds_delete_listener(l); // the reader keeps its own copy
  e_->reader = Entity(check(reader, "create FrameTracks reader with a listener"));
}

FrameListener::~FrameListener() = default; // deleting the reader waits for a listener call

} // namespace motiontrack::net
