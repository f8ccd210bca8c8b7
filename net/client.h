// The client library behind motiontrack-client (and any other client):
// stream statuses, each stream's FrameTracks as they come, and commands
// with their replies. Not thread-safe: one thread uses a Client.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "net/net_types.h"
#include "net/participant.h"

namespace motiontrack::net {

class Client {
public:
  // stream_filter: only this stream's frames are kept ("" for all).
  Client(Participant& participant, const QosParams& qos = {},
         const std::string& stream_filter = {});
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // Every stream's latest status, waiting up to timeout_s for at least one.
  // A stream whose server is gone (no live writer of its status: killed,
  // or silent past the liveliness lease) has state "server lost", unless
  // it had ended or failed before.
  std::vector<StatusData> streams(double timeout_s);
  // The next frames (in order per stream), waiting up to timeout_s.
  std::vector<FrameData> frames(double timeout_s);
  // Sends a command and waits for its reply; std::nullopt after timeout_s.
  // The first call creates the command writer and reply reader; throws
  // std::runtime_error when DDS refuses them (DDS Security: a viewer).
  std::optional<ReplyData> call(CommandData command, double timeout_s);
  // True while some server's writers are alive (liveliness).
  bool server_alive();
  const std::string& client_id() const { return client_id_; }

  struct Entities;

private:
  void open_commands();
  std::unique_ptr<Entities> e_;
  std::string client_id_, stream_filter_;
  int64_t next_request_ = 1;
  bool first_call_ = true;
  std::map<std::string, StatusData> status_;
};

// Push delivery of FrameTracks: the callback runs on Cyclone DDS's receive
// thread as each sample arrives (no polling, no extra thread hop), so it
// must be quick and must not call back into DDS for long.
class FrameListener {
public:
  using Callback = std::function<void(const FrameData&)>;
  FrameListener(Participant& participant, const QosParams& qos, Callback callback);
  ~FrameListener();
  FrameListener(const FrameListener&) = delete;
  FrameListener& operator=(const FrameListener&) = delete;
  void deliver(const FrameData& f) { callback_(f); } // (called by the listener)

  struct Entities;

private:
  std::unique_ptr<Entities> e_;
  Callback callback_;
};

} // namespace motiontrack::net
