// The gateway's HTTP side (civetweb): the page's static files, the JSON
// API, and the WebSocket endpoint /ws that streams previews, tracks and
// statuses to each browser.
//
//   GET    /api/streams                        every stream's status
//   POST   /api/streams                        {"server","id","uri"} or {"server","entry"}:
//                                              a camera added (ADD_STREAM) → 201 {"server"}
//   DELETE /api/streams/{id}                   the camera removed (REMOVE_STREAM) → 200, or
//                                              202 with a note while it still drains
//   GET    /api/streams/{id}/tracks            its targets (a LIST_TARGETS command)
//   POST   /api/streams/{id}/targets           {"x","y","w","h","label"?} → 201 {"track_id"}
//   DELETE /api/streams/{id}/targets/{track}   → 200
//   GET    /api/gateway                        viewers and relay counters
//
// Errors are JSON {"ok": false, "error": "..."} with a status that says
// who is wrong: 400 a malformed request, 401 a missing or wrong token, 404
// an unknown stream or track, 405 a wrong method, 422 a target or camera
// the server refused (outside the frame, limits...), 504 no server
// answered; 503 (civetweb's text) a client address past its connections.
// Control actions need the token when the config requires it; POST needs
// Content-Type application/json, so another site's page cannot send one
// without a CORS preflight (which is never granted). On loopback, the Host
// header must name a loopback host (no DNS rebinding); a WebSocket from a
// browser must come from the gateway's own origin. One client address has
// at most max_connections_per_address connections served at once; a
// request on one past that is answered 503 (web/connection_limit.h).
//
// civetweb's threads serve requests and hold each WebSocket's read loop;
// writes to a WebSocket come from its Viewer's own thread.
#pragma once

#include <string>
#include <vector>

#include "web/connection_limit.h"
#include "web/gateway.h"
#include "web/gateway_config.h"

struct mg_context;
struct mg_connection;

namespace motiontrack::web {

class HttpServer {
public:
  HttpServer(const GatewayConfig& config, Gateway& gateway);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int port() const { return port_; }
  const std::string& static_root() const { return static_root_; }

private:
  static int on_api(mg_connection* conn, void* self);
  static int on_static(mg_connection* conn, void* self);
  static int on_ws_connect(const mg_connection* conn, void* self);
  static void on_ws_ready(mg_connection* conn, void* self);
  static int on_ws_data(mg_connection* conn, int bits, char* data, size_t len, void* self);
  static void on_ws_close(const mg_connection* conn, void* self);
  static void on_connection_closed(const mg_connection* conn);
  static int on_begin_request(mg_connection* conn);

  // The JSON API: a table of routes (method, path, what is checked first,
  // handler), one handler a route.
  struct Request;
  struct Route;
  static const std::vector<Route>& routes();
  int api(mg_connection* conn);
  int gateway_info(const Request& q);
  int list_streams(const Request& q);
  int add_stream(const Request& q);
  int remove_stream(const Request& q);
  int list_tracks(const Request& q);
  int add_target(const Request& q);
  int remove_target(const Request& q);
  bool authorised(mg_connection* conn) const;
  bool host_allowed(const mg_connection* conn) const;
  bool origin_allowed(const mg_connection* conn) const;

  GatewayConfig cfg_;
  Gateway& gateway_;
  ConnectionLimit per_address_;
  std::string static_root_;
  mg_context* ctx_ = nullptr;
  int port_ = 0;
};

// The source tree's web/static (where the page lives when no static_root is
// configured).
std::string default_static_root();

} // namespace motiontrack::web
