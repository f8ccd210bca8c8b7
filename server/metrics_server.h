// The HTTP /metrics endpoint (civetweb), bound to 127.0.0.1 unless the
// config says otherwise. civetweb serves on its own threads; the handler
// only reads the pipeline's atomics and its status under its small lock.
#pragma once

#include <functional>
#include <string>

struct mg_context;
struct mg_connection;

namespace motiontrack {

class MetricsServer {
public:
  using Render = std::function<std::string()>;
  // Throws std::runtime_error naming the address and port when it cannot bind.
  MetricsServer(const std::string& address, int port, Render render);
  ~MetricsServer();
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  int port() const { return port_; } // the bound port (useful with port 0)

private:
  static int handle(::mg_connection* conn, void* self);
  mg_context* ctx_ = nullptr;
  Render render_;
  int port_ = 0;
};

} // namespace motiontrack
