#include "net/command_server.h"

#include "net/topics.h"
#include "net/wire_convert.h"

namespace motiontrack::net {

// Deleted in reverse order: the waitset before what it waits on.
struct CommandServer::Entities {
  Entity reader, writer, guard, waitset;
};

CommandServer::CommandServer(Participant& p, Handler handler)
    : handler_(std::move(handler)), e_(std::make_unique<Entities>()) {
  const Topics t = create_topics(p.handle());
  Qos q;
  command_qos(q.q);
  e_->reader = Entity(
      check(dds_create_reader(p.handle(), t.commands, q.q, nullptr), "create Command reader"));
  e_->writer = Entity(
      check(dds_create_writer(p.handle(), t.replies, q.q, nullptr), "create CommandReply writer"));
  e_->guard = Entity(check(dds_create_guardcondition(p.handle()), "create guard condition"));
  e_->waitset = Entity(check(dds_create_waitset(p.handle()), "create waitset"));
  // The read condition belongs to the reader and goes with it.
  const dds_entity_t cond =
      check(dds_create_readcondition(e_->reader.get(), DDS_ANY_STATE), "create read condition");
  check(dds_waitset_attach(e_->waitset.get(), cond, 0), "attach read condition");
  check(dds_waitset_attach(e_->waitset.get(), e_->guard.get(), 1), "attach guard condition");
  thread_ = std::thread([this] { run(); });
}

CommandServer::~CommandServer() {
  stop_.store(true);
  dds_set_guardcondition(e_->guard.get(), true);
  thread_.join();
}

void CommandServer::run() {
  while (!stop_.load()) {
    dds_waitset_wait(e_->waitset.get(), nullptr, 0, DDS_SECS(1));
    std::vector<CommandData> commands;
    {
      const Taken<motiontrack_wire_Command, 16> taken(e_->reader.get());
      for (int i = 0; i < taken.size(); ++i)
        if (taken.info(i).valid_data)
          commands.push_back(wire::from_wire(taken[i]));
    }
    for (const auto& c : commands) {
      ReplyData r;
      try {
        r = handler_(c);
      } catch (const std::exception& e) {
        r.ok = false;
        r.error = std::string("internal error: ") + e.what();
      }
      r.client_id = c.client_id;
      r.request_id = c.request_id;
      std::vector<motiontrack_wire_Track> targets;
      const motiontrack_wire_CommandReply w = wire::to_wire(r, targets);
      // A failed reply is the client's timeout, not the server's crash.
      // Unregistered once written, as the command was: a reply is an
      // instance of its own, which a live server would otherwise keep for
      // ever, and so would every client's reader (memory grew with every
      // command).
      if (dds_write(e_->writer.get(), &w) == DDS_RETCODE_OK)
        dds_unregister_instance(e_->writer.get(), &w);
    }
  }
}

} // namespace motiontrack::net
