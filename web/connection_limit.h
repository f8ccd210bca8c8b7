// How many connections each client address has open on the gateway, and
// which of them are past the limit (gateway.max_connections_per_address).
//
// civetweb names a connection's address only with its first request and
// has no way to refuse a connection before; so a connection is counted
// from its first request, and one past the limit has that request (a
// WebSocket upgrade too) answered 503 and is closed. One address therefore
// cannot hold more than the limit of the gateway's workers with requests
// or viewers; a socket that sends no request is bounded by the request
// timeout instead. civetweb reuses a worker's connection object, so the
// key is only valid until closed(). Thread-safe.
#pragma once

#include <cstddef>
#include <map>
#include <mutex>
#include <string>

namespace motiontrack::web {

class ConnectionLimit {
public:
  explicit ConnectionLimit(int per_address) : limit_(per_address) {}

  // A request on a connection from address (key: anything unique while it
  // is open); counted at its first, and false for every request of one
  // past the limit (0: no limit).
  bool opened(const void* key, const std::string& address);
  void closed(const void* key);
  bool over(const void* key) const; // opened past the limit
  int open_from(const std::string& address) const;

private:
  const int limit_;
  mutable std::mutex mu_;
  std::map<std::string, int> per_address_;
  struct Entry {
    std::string address;
    bool over = false;
  };
  std::map<const void*, Entry> connections_;
};

} // namespace motiontrack::web
