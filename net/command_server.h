// The control topic, server side: takes every Command, hands it to the
// handler and writes its CommandReply (same client_id and request_id).
//
// The handler runs on this object's own thread and must return quickly:
// a command that is carried out later (a target command waits for its
// stream's next frame) comes back as an Answer to be polled, and this
// thread goes on with the next commands meanwhile.
//
// Each writer's commands are admitted by a CommandBudget as they arrive
// (a filter on DDS's receive path): one over its budget is refused at once,
// and one beyond the refusals' rate, or from a writer that holds too many
// commands registered (it never unregisters them), is dropped before DDS
// stores anything of it. So no client can make the server's memory grow.
// The handler must answer, success or a clear error, and never throw (an
// exception becomes an error reply naming it).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <thread>

#include "net/command_budget.h"
#include "net/net_types.h"
#include "net/participant.h"

namespace motiontrack::net {

// A handler's answer: the reply now, or a poll that gives it once there
// (std::nullopt until then; it must not block). A poll that keeps its own
// deadline gives its own timeout reply.
struct Answer {
  Answer(ReplyData r) : reply(std::move(r)) {} // NOLINT: a reply is an answer
  explicit Answer(std::function<std::optional<ReplyData>()> poll) : later(std::move(poll)) {}
  std::optional<ReplyData> reply;
  std::function<std::optional<ReplyData>()> later;
};

// The reply, waiting for it (by polling) when it comes later; for callers
// that have no loop of their own (tests, the fuzzer).
ReplyData wait_for_reply(Answer a, std::chrono::milliseconds limit = std::chrono::seconds(10));

class CommandServer {
public:
  using Handler = std::function<Answer(const CommandData&)>;
  CommandServer(Participant& participant, Handler handler, CommandBudgetParams budget = {});
  ~CommandServer();
  CommandServer(const CommandServer&) = delete;
  CommandServer& operator=(const CommandServer&) = delete;

  struct Entities;
  struct Pending;
  struct Gate;

private:
  void run();
  void take_commands();
  void start(const CommandData& c, uint64_t instance);
  void poll_pending(bool stopping);
  void write_reply(const CommandData& c, ReplyData r);

  Handler handler_;
  std::unique_ptr<Gate> gate_; // before e_: the reader's filter uses it
  std::unique_ptr<Entities> e_;
  std::atomic<bool> stop_{false};
  std::thread thread_; // last: it uses the rest
};

} // namespace motiontrack::net
