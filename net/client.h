// The client library behind motiontrack-client, the web gateway and any
// other client, in parts that a program takes as it needs them:
//   StatusReader   every stream's status, "server lost" when its server goes;
//   CommandCaller  commands with their replies (only an operator needs it:
//                  under DDS Security a viewer may not have one);
//   FrameListener  FrameTracks pushed as they arrive (the gateway);
//   Client         the three a command-line client uses, with FrameTracks
//                  polled in order (frames()).
// Not thread-safe: one thread uses each object (FrameListener's callback
// runs on DDS's thread).
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "net/net_types.h"
#include "net/participant.h"

namespace motiontrack::net {

class StatusReader {
public:
  explicit StatusReader(Participant& participant, const QosParams& qos = {});
  ~StatusReader();
  StatusReader(const StatusReader&) = delete;
  StatusReader& operator=(const StatusReader&) = delete;
  // Every stream's latest status, waiting up to timeout_s for at least one
  // and, the first time, for the servers being discovered to have settled
  // (no new status writer for a second) and to have each said something.
  // A stream whose server is gone (no live writer of its status: killed,
  // or silent past the liveliness lease) has state "server lost", unless
  // it had ended or failed before. A stream removed from its server (its
  // last status says "removed") is no longer listed.
  std::vector<StatusData> streams(double timeout_s);

  struct Entities;

private:
  std::unique_ptr<Entities> e_;
  std::map<std::string, StatusData> status_;
};

class CommandCaller {
public:
  // Creates the Command writer and the CommandReply reader; throws
  // std::runtime_error when DDS refuses them (DDS Security: a viewer).
  explicit CommandCaller(Participant& participant);
  ~CommandCaller();
  CommandCaller(const CommandCaller&) = delete;
  CommandCaller& operator=(const CommandCaller&) = delete;
  // Sends a command and waits for its reply; std::nullopt after timeout_s.
  std::optional<ReplyData> call(CommandData command, double timeout_s);
  const std::string& client_id() const { return client_id_; }

  struct Entities;

private:
  bool every_server_hears_back(std::chrono::steady_clock::time_point now);

  std::unique_ptr<Entities> e_;
  std::string client_id_;
  int64_t next_request_ = 1;
  bool first_call_ = true;
};

class Client {
public:
  // stream_filter: only this stream's frames are kept ("" for all).
  Client(Participant& participant, const QosParams& qos = {},
         const std::string& stream_filter = {});
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  std::vector<StatusData> streams(double timeout_s) { return status_.streams(timeout_s); }
  // The next frames (in order per stream), waiting up to timeout_s.
  std::vector<FrameData> frames(double timeout_s);
  // The first call makes the CommandCaller (a client that only watches
  // never asks DDS for a Command writer); throws when DDS refuses it.
  std::optional<ReplyData> call(CommandData command, double timeout_s);
  // True while some server's writers are alive (liveliness).
  bool server_alive();

  struct Entities;

private:
  Participant& participant_;
  std::unique_ptr<Entities> e_;
  std::string stream_filter_;
  StatusReader status_;
  std::unique_ptr<CommandCaller> commands_;
};

// Push delivery of FrameTracks: the callback runs on Cyclone DDS's receive
// thread as each sample arrives (no polling, no extra thread hop), so it
// must be quick and must not call back into DDS for long.
class FrameListener {
public:
  using Callback = std::function<void(const FrameData&)>;
  // others_only: frames written by this participant are not delivered (a
  // standby watching its primary must not see its own).
  FrameListener(Participant& participant, const QosParams& qos, Callback callback,
                bool others_only = false);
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
