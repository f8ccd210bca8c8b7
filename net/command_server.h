// The control topic, server side: takes every Command, hands it to the
// handler and writes its CommandReply (same client_id and request_id). The
// handler runs on this object's own thread, one command at a time; it must
// answer, success or a clear error, and never throw (an exception becomes
// an error reply naming it).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <thread>

#include "net/net_types.h"
#include "net/participant.h"

namespace motiontrack::net {

class CommandServer {
public:
  using Handler = std::function<ReplyData(const CommandData&)>;
  CommandServer(Participant& participant, Handler handler);
  ~CommandServer();
  CommandServer(const CommandServer&) = delete;
  CommandServer& operator=(const CommandServer&) = delete;

  struct Entities;

private:
  void run();
  Handler handler_;
  std::unique_ptr<Entities> e_;
  std::atomic<bool> stop_{false};
  std::thread thread_; // last: it uses the rest
};

} // namespace motiontrack::net
