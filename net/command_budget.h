// How many commands one writer may have carried out: a token bucket (a
// sustained rate and a burst) and a bound on its commands still under way,
// plus a bound on every writer's together. One client's flood then gets
// refusals at once instead of delaying every other client's commands past
// their timeout, and what the server holds for it stays bounded.
//
// Writers are told apart by DDS's publication handle, which a client cannot
// choose (unlike the client_id in the sample). Pure logic, no DDS: the
// caller passes the clock.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <unordered_map>

namespace motiontrack::net {

struct CommandBudgetParams {
  double rate = 200;          // commands a second, per writer, sustained
  double burst = 400;         // commands at once, per writer
  int in_flight = 64;         // per writer: admitted and not answered yet
  int in_flight_total = 1024; // every writer's together
  std::size_t writers = 4096; // told apart at most; the rest share one budget
  // Refusals answered a second, per writer; a flood's commands beyond them
  // are dropped unanswered, so that answering a flood cannot cost the
  // server more than the flood's budget does.
  double refusal_rate = 100;
};

class CommandBudget {
public:
  using Clock = std::chrono::steady_clock;
  explicit CommandBudget(CommandBudgetParams p = {});
  struct Admission {
    std::string refusal; // empty: the command may go ahead
    uint64_t budget = 0; // whose budget it counts against: give it to done()
    bool answer = true;  // false: refused, and over the refusals' rate too
  };
  // An admitted command counts as under way until done(); a refused one
  // carries why, for its reply.
  Admission admit(uint64_t writer, Clock::time_point now);
  // The admitted command has been answered.
  void done(uint64_t budget);
  int in_flight() const { return total_in_flight_; }
  std::size_t writers_known() const { return writers_.size(); }

private:
  struct Writer {
    double tokens = 0;
    double refusal_tokens = 0;
    Clock::time_point refilled{};
    int in_flight = 0;
  };
  uint64_t budget_of(uint64_t writer, Clock::time_point now);
  void forget_idle(Clock::time_point now);

  CommandBudgetParams p_;
  std::unordered_map<uint64_t, Writer> writers_;
  int total_in_flight_ = 0;
  Clock::time_point last_forget_{};
};

} // namespace motiontrack::net
