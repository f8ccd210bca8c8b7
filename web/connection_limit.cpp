#include "web/connection_limit.h"

namespace motiontrack::web {

bool ConnectionLimit::opened(const void* key, const std::string& address) {
  std::lock_guard lock(mu_);
  if (const auto it = connections_.find(key); it != connections_.end())
    return !it->second.over; // a later request of a counted connection
  const int n = ++per_address_[address];
  const bool over = limit_ > 0 && n > limit_;
  connections_[key] = Entry{address, over};
  return !over;
}

void ConnectionLimit::closed(const void* key) {
  std::lock_guard lock(mu_);
  const auto it = connections_.find(key);
  if (it == connections_.end())
    return;
  const auto a = per_address_.find(it->second.address);
  if (a != per_address_.end() && --a->second <= 0)
    per_address_.erase(a); // no entry left behind per address ever seen
  connections_.erase(it);
}

bool ConnectionLimit::over(const void* key) const {
  std::lock_guard lock(mu_);
  const auto it = connections_.find(key);
  return it != connections_.end() && it->second.over;
}

int ConnectionLimit::open_from(const std::string& address) const {
  std::lock_guard lock(mu_);
  const auto it = per_address_.find(address);
  return it == per_address_.end() ? 0 : it->second;
}

} // namespace motiontrack::web
