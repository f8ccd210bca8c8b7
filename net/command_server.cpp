#include "net/command_server.h"

#include <mutex>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "net/topics.h"
#include "net/wire_convert.h"

namespace motiontrack::net {

namespace {
// What one round takes before it looks at the answers under way again, so
// that a flood of new commands cannot hold back the replies of old ones.
constexpr int kMaxTakenPerRound = 1024;
// How often answers under way are polled, and how long any may take (a
// handler's poll keeps a shorter deadline of its own).
constexpr auto kPollInterval = std::chrono::milliseconds(2);
constexpr auto kAnswerLimit = std::chrono::seconds(10);
// Commands a writer may hold registered (written, not unregistered); DDS
// keeps an instance for each. A client unregisters each command once
// written (net/client.cpp), so only a misbehaving one comes near this.
constexpr std::size_t kMaxRegisteredPerWriter = 256;

ReplyData internal_error(const std::exception& e) {
  ReplyData r;
  r.ok = false;
  r.error = std::string("internal error: ") + e.what();
  return r;
}
} // namespace

ReplyData wait_for_reply(Answer a, std::chrono::milliseconds limit) {
  if (a.reply)
    return *a.reply;
  const auto until = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < until) {
    if (std::optional<ReplyData> r = a.later())
      return *r;
    std::this_thread::sleep_for(kPollInterval);
  }
  ReplyData r;
  r.ok = false;
  r.error = "timed out: no answer within " + std::to_string(limit.count()) + " ms";
  return r;
}

// What is decided as a command arrives, on DDS's receive thread (the
// reader's filter), and read by this object's thread as it takes the
// command. Never held while calling DDS: the filter runs under the
// reader's own lock.
struct CommandServer::Gate {
  struct Decision {
    uint64_t budget = 0;
    std::string refusal;
  };
  explicit Gate(CommandBudgetParams p) : budget(p) {}
  bool accept(uint64_t writer, uint64_t instance);
  std::mutex mu;
  CommandBudget budget;
  std::unordered_map<uint64_t, Decision> decisions;                      // by instance
  std::unordered_map<uint64_t, std::unordered_set<uint64_t>> registered; // writer's instances
};

bool CommandServer::Gate::accept(uint64_t writer, uint64_t instance) {
  const std::lock_guard lock(mu);
  std::unordered_set<uint64_t>& held = registered[writer];
  if (decisions.count(instance))
    return true; // a second sample of a command not taken yet: decided once
  if (held.size() >= kMaxRegisteredPerWriter && !held.count(instance))
    return false;
  const CommandBudget::Admission a = budget.admit(writer, std::chrono::steady_clock::now());
  if (!a.refusal.empty() && !a.answer)
    return false;
  held.insert(instance);
  decisions[instance] = {a.budget, a.refusal};
  return true;
}

namespace {
bool admit_command(const dds_sample_info_t* info, void* gate) {
  return static_cast<CommandServer::Gate*>(gate)->accept(info->publication_handle,
                                                         info->instance_handle);
}
} // namespace

struct CommandServer::Pending {
  CommandData command; // its ids, for the reply
  uint64_t budget = 0;
  std::chrono::steady_clock::time_point deadline;
  std::function<std::optional<ReplyData>()> poll;
};

// Deleted in reverse order: the waitset before what it waits on.
struct CommandServer::Entities {
  Entity reader, writer, guard, waitset;
  std::vector<Pending> pending;
};

CommandServer::CommandServer(Participant& p, Handler handler, CommandBudgetParams budget)
    : handler_(std::move(handler)), gate_(std::make_unique<Gate>(budget)),
      e_(std::make_unique<Entities>()) {
  Qos q;
  command_qos(q.q);
  // A topic entity of the reader's own, since the filter is the topic's.
  const dds_entity_t commands = create_topic(p.handle(), TopicKind::Commands);
  dds_topic_filter filter{};
  filter.mode = DDS_TOPIC_FILTER_SAMPLEINFO_ARG;
  filter.f.sampleinfo_arg = &admit_command;
  filter.arg = gate_.get();
  check(dds_set_topic_filter_extended(commands, &filter), "set the Command filter");
  e_->reader =
      Entity(check(dds_create_reader(p.handle(), commands, q.q, nullptr), "create Command reader"));
  e_->writer = Entity(check(
      dds_create_writer(p.handle(), create_topic(p.handle(), TopicKind::Replies), q.q, nullptr),
      "create CommandReply writer"));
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
    const auto wait = e_->pending.empty() ? std::chrono::nanoseconds(std::chrono::seconds(1))
                                          : std::chrono::nanoseconds(kPollInterval);
    dds_waitset_wait(e_->waitset.get(), nullptr, 0, wait.count());
    take_commands();
    poll_pending(false);
  }
  poll_pending(true);
}

void CommandServer::take_commands() {
  for (int taken_this_round = 0; taken_this_round < kMaxTakenPerRound;) {
    std::vector<std::pair<CommandData, uint64_t>> commands;
    std::vector<std::pair<uint64_t, uint64_t>> unregistered; // writer, instance
    {
      const Taken<motiontrack_wire_Command, 64> taken(e_->reader.get());
      taken_this_round += taken.size();
      for (int i = 0; i < taken.size(); ++i) {
        const dds_sample_info_t& info = taken.info(i);
        if (info.instance_state != DDS_IST_ALIVE)
          unregistered.emplace_back(info.publication_handle, info.instance_handle);
        if (info.valid_data)
          commands.emplace_back(wire::from_wire(taken[i]), info.instance_handle);
      }
      if (taken.size() < 64)
        taken_this_round = kMaxTakenPerRound; // drained
    }
    if (!unregistered.empty()) {
      const std::lock_guard lock(gate_->mu);
      for (const auto& [writer, instance] : unregistered) {
        const auto it = gate_->registered.find(writer);
        if (it == gate_->registered.end())
          continue;
        it->second.erase(instance);
        if (it->second.empty())
          gate_->registered.erase(it);
      }
    }
    for (const auto& [c, instance] : commands)
      start(c, instance);
  }
}

void CommandServer::start(const CommandData& c, uint64_t instance) {
  Gate::Decision admitted;
  {
    const std::lock_guard lock(gate_->mu);
    const auto it = gate_->decisions.find(instance);
    if (it == gate_->decisions.end())
      return; // decided before: a second sample of one command
    admitted = std::move(it->second);
    gate_->decisions.erase(it);
  }
  if (!admitted.refusal.empty()) {
    ReplyData r;
    r.ok = false;
    // Says nothing of whether this server has the stream: with several
    // servers, the caller waits briefly for another one's answer.
    r.has_stream = false;
    r.error = admitted.refusal;
    write_reply(c, std::move(r));
    return;
  }
  const auto done = [&] {
    const std::lock_guard lock(gate_->mu);
    gate_->budget.done(admitted.budget);
  };
  try {
    Answer a = handler_(c);
    if (!a.reply && a.later) {
      e_->pending.push_back({c, admitted.budget, std::chrono::steady_clock::now() + kAnswerLimit,
                             std::move(a.later)});
      return;
    }
    write_reply(c, a.reply.value_or(ReplyData{}));
  } catch (const std::exception& e) {
    write_reply(c, internal_error(e));
  }
  done();
}

void CommandServer::poll_pending(bool stopping) {
  auto& pending = e_->pending;
  const auto now = std::chrono::steady_clock::now();
  for (auto it = pending.begin(); it != pending.end();) {
    std::optional<ReplyData> r;
    try {
      r = it->poll();
    } catch (const std::exception& e) {
      r = internal_error(e);
    }
    if (!r && (stopping || now >= it->deadline)) {
      r.emplace();
      r->ok = false;
      r->error = stopping ? "the server is stopping: the command may not have been carried out"
                          : "timed out: the server did not carry the command out in time";
    }
    if (!r) {
      ++it;
      continue;
    }
    write_reply(it->command, std::move(*r));
    {
      const std::lock_guard lock(gate_->mu);
      gate_->budget.done(it->budget);
    }
    it = pending.erase(it);
  }
}

void CommandServer::write_reply(const CommandData& c, ReplyData r) {
  r.client_id = c.client_id;
  r.request_id = c.request_id;
  std::vector<motiontrack_wire_Track> targets;
  const motiontrack_wire_CommandReply w = wire::to_wire(r, targets);
  // A failed reply is the client's timeout, not the server's crash.
  // Unregistered once written, as the command was: a reply is an instance
  // of its own, which a live server would otherwise keep for ever, and so
  // would every client's reader.
  if (dds_write(e_->writer.get(), &w) == DDS_RETCODE_OK)
    dds_unregister_instance(e_->writer.get(), &w);
}

} // namespace motiontrack::net
