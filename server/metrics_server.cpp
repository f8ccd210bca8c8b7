#include "server/metrics_server.h"

#include <cstring>
#include <stdexcept>

#include <civetweb.h>

namespace motiontrack {

MetricsServer::MetricsServer(const std::string& address, int port, Render render)
    : render_(std::move(render)) {
  mg_init_library(0);
  const std::string listen = address + ":" + std::to_string(port);
  const char* options[] = {"listening_ports", listen.c_str(), "num_threads", "2", nullptr};
  mg_callbacks callbacks{};
  ctx_ = mg_start(&callbacks, nullptr, options);
  if (!ctx_)
    throw std::runtime_error("metrics: cannot listen on " + listen +
                             " (in use, or not an address of this machine)");
  mg_server_port ports[1];
  if (mg_get_server_ports(ctx_, 1, ports) >= 1)
    port_ = ports[0].port;
  mg_set_request_handler(ctx_, "/metrics", &MetricsServer::handle, this);
}

MetricsServer::~MetricsServer() {
  if (ctx_)
    mg_stop(ctx_);
}

int MetricsServer::handle(::mg_connection* conn, void* self) {
  const mg_request_info* req = mg_get_request_info(conn);
  if (std::strcmp(req->request_method, "GET") != 0) {
    mg_send_http_error(conn, 405, "only GET");
    return 405;
  }
  const std::string body = static_cast<MetricsServer*>(self)->render_();
  mg_printf(conn,
            "HTTP/1.1 200 OK\r\nContent-Type: text/plain; version=0.0.4; charset=utf-8\r\n"
            "Content-Length: %zu\r\nConnection: close\r\n\r\n",
            body.size());
  mg_write(conn, body.data(), body.size());
  return 200;
}

} // namespace motiontrack
