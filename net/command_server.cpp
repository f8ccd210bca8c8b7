#include "net/command_server.h"

#include "net/topics.h"
#include "net/wire_convert.h"

namespace motiontrack::net {

CommandServer::CommandServer(Participant& p, Handler handler) : handler_(std::move(handler)) {
  const Topics t = create_topics(p.handle());
  Qos q;
  command_qos(q.q);
  reader_ = check(dds_create_reader(p.handle(), t.commands, q.q, nullptr), "create Command reader");
  writer_ =
      check(dds_create_writer(p.handle(), t.replies, q.q, nullptr), "create CommandReply writer");
  waitset_ = check(dds_create_waitset(p.handle()), "create waitset");
  guard_ = check(dds_create_guardcondition(p.handle()), "create guard condition");
  const dds_entity_t cond =
      check(dds_create_readcondition(reader_, DDS_ANY_STATE), "create read condition");
  check(dds_waitset_attach(waitset_, cond, 0), "attach read condition");
  check(dds_waitset_attach(waitset_, guard_, 1), "attach guard condition");
  thread_ = std::thread([this] { run(); });
}

CommandServer::~CommandServer() {
  stop_.store(true);
  dds_set_guardcondition(guard_, true);
  thread_.join();
  for (dds_entity_t e : {waitset_, guard_, reader_, writer_})
    dds_delete(e);
}

void CommandServer::run() {
  while (!stop_.load()) {
    dds_waitset_wait(waitset_, nullptr, 0, DDS_SECS(1));
    std::vector<CommandData> commands;
    {
      const Taken<motiontrack_wire_Command, 16> taken(reader_);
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
      for (const auto& t : r.targets)
        targets.push_back(wire::to_wire(t));
      motiontrack_wire_CommandReply w{};
      w.client_id = wire::cstr(r.client_id);
      w.request_id = r.request_id;
      w.ok = r.ok;
      w.has_stream = r.has_stream;
      w.error = wire::cstr(r.error);
      w.track_id = r.track_id;
      w.server = wire::cstr(r.server);
      w.note = wire::cstr(r.note);
      w.targets._length = w.targets._maximum = uint32_t(targets.size());
      w.targets._buffer = targets.data();
      dds_write(writer_, &w); // a failed reply is the client's timeout, not the server's crash
    }
  }
}

} // namespace motiontrack::net
