#include "net/command_budget.h"

#include <algorithm>
#include <cmath>

namespace motiontrack::net {

namespace {
// The key of the budget that writers beyond the tracked number share.
constexpr uint64_t kSharedWriter = 0;

std::string count_text(double v) {
  return std::to_string(static_cast<long long>(std::llround(v)));
}
} // namespace

CommandBudget::CommandBudget(CommandBudgetParams p) : p_(p) {}

uint64_t CommandBudget::budget_of(uint64_t key, Clock::time_point now) {
  if (!writers_.count(key) && writers_.size() >= p_.writers) {
    forget_idle(now);
    if (writers_.size() >= p_.writers)
      key = kSharedWriter;
  }
  const auto [it, added] = writers_.try_emplace(key);
  if (added) {
    it->second.tokens = p_.burst;
    it->second.refusal_tokens = p_.refusal_rate;
    it->second.refilled = now;
  }
  return key;
}

// A writer with nothing under way whose bucket has refilled is
// indistinguishable from a new one: it is dropped, so that clients that
// come and go (each with a writer of its own) leave nothing behind.
void CommandBudget::forget_idle(Clock::time_point now) {
  last_forget_ = now;
  const auto refill = std::chrono::duration<double>(p_.burst / p_.rate);
  for (auto it = writers_.begin(); it != writers_.end();)
    it = it->second.in_flight == 0 && now - it->second.refilled >= refill ? writers_.erase(it)
                                                                          : std::next(it);
}

CommandBudget::Admission CommandBudget::admit(uint64_t key, Clock::time_point now) {
  if (now - last_forget_ >= std::chrono::seconds(1))
    forget_idle(now);
  Admission a;
  a.budget = budget_of(key, now);
  Writer& w = writers_.at(a.budget);
  const double elapsed = std::chrono::duration<double>(now - w.refilled).count();
  w.tokens = std::min(p_.burst, w.tokens + std::max(0.0, elapsed) * p_.rate);
  w.refusal_tokens =
      std::min(p_.refusal_rate, w.refusal_tokens + std::max(0.0, elapsed) * p_.refusal_rate);
  w.refilled = now;
  if (w.tokens < 1)
    a.refusal = "busy: more than " + count_text(p_.rate) +
                " commands a second from this client (the server's limit); try again shortly";
  else if (w.in_flight >= p_.in_flight)
    a.refusal = "busy: " + std::to_string(p_.in_flight) +
                " commands from this client are still being carried out; wait for their replies";
  else if (total_in_flight_ >= p_.in_flight_total)
    a.refusal = "busy: the server has " + std::to_string(p_.in_flight_total) +
                " commands under way; try again shortly";
  if (!a.refusal.empty()) {
    a.answer = w.refusal_tokens >= 1;
    if (a.answer)
      w.refusal_tokens -= 1;
    return a;
  }
  w.tokens -= 1;
  ++w.in_flight;
  ++total_in_flight_;
  return a;
}

void CommandBudget::done(uint64_t budget) {
  const auto it = writers_.find(budget);
  if (it == writers_.end() || it->second.in_flight == 0)
    return;
  --it->second.in_flight;
  --total_in_flight_;
}

} // namespace motiontrack::net
