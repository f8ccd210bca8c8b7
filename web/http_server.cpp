#include "web/http_server.h"

#include "net/heap_use.h"
#include "net/limits.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <civetweb.h>
#include <nlohmann/json.hpp>

#include "net/track_json.h"
#include "web/json_codec.h"
#include "web/requests.h"
#include "web/static_files.h"

namespace motiontrack::web {

namespace {

using nlohmann::json;

const char* reason(int status) {
  switch (status) {
  case 200:
    return "OK";
  case 201:
    return "Created";
  case 202:
    return "Accepted";
  case 400:
    return "Bad Request";
  case 401:
    return "Unauthorized";
  case 403:
    return "Forbidden";
  case 404:
    return "Not Found";
  case 405:
    return "Method Not Allowed";
  case 413:
    return "Payload Too Large";
  case 422:
    return "Unprocessable Entity";
  case 504:
    return "Gateway Timeout";
  default:
    return "Error";
  }
}

int send(mg_connection* conn, int status, const std::string& type, const std::string& body,
         const std::string& extra_headers = {}) {
  mg_printf(conn,
            "HTTP/1.1 %d %s\r\nContent-Type: %s\r\nContent-Length: %zu\r\n"
            "Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n%s"
            "Connection: close\r\n\r\n",
            status, reason(status), type.c_str(), body.size(), extra_headers.c_str());
  if (std::strcmp(mg_get_request_info(conn)->request_method, "HEAD") != 0)
    mg_write(conn, body.data(), body.size());
  return status;
}

// Text that is not UTF-8 is replaced, never thrown on: a reply quotes what
// a client sent.
int send_json(mg_connection* conn, int status, const json& j, const std::string& extra = {}) {
  return send(conn, status, "application/json",
              j.dump(-1, ' ', false, json::error_handler_t::replace), extra);
}

int send_error(mg_connection* conn, int status, const std::string& message,
               const std::string& extra = {}) {
  return send_json(conn, status, {{"ok", false}, {"error", message}}, extra);
}

// The request's path, percent-decoded, NULs kept (decode_url is off).
std::string request_path(const mg_request_info* req) {
  const char* raw = req->local_uri_raw ? req->local_uri_raw : req->local_uri;
  return raw ? percent_decode(raw) : std::string();
}

constexpr size_t kMaxBody = 64 * 1024;
constexpr std::chrono::milliseconds kBodyDeadline{5000};
// Workers beyond the viewers' and the page's own: civetweb 1.15 has no
// per-address connection limit and no hook at accept, so a socket that
// never sends its request holds a worker until request_timeout_ms. With
// this many spare, 200 idle sockets leave the page workers free
// (WebHttp.TwoHundredIdleConnectionsDoNotStallThePage); each costs a
// thread's stack (virtual) and no more.
constexpr int kSpareWorkers = 256;

// A request body: read whole, or refused for its size or its pace.
struct Body {
  enum class Outcome { Read, TooLarge, TooSlow } outcome = Outcome::Read;
  std::string bytes;
};

// Reads a request body of at most `limit` bytes within `deadline`. A
// declared length over the limit is refused before a byte is read (a
// client announcing 10 MB cannot hold a worker waiting for it), and a body
// that trickles in, each read within civetweb's request timeout, is cut
// off at the deadline.
Body read_body(mg_connection* conn, size_t limit, std::chrono::milliseconds deadline) {
  Body body;
  const mg_request_info* info = mg_get_request_info(conn);
  if (info && info->content_length > 0 && uint64_t(info->content_length) > limit) {
    body.outcome = Body::Outcome::TooLarge;
    return body;
  }
  const auto end = std::chrono::steady_clock::now() + deadline;
  char buf[4096];
  for (;;) {
    if (std::chrono::steady_clock::now() > end) {
      body.outcome = Body::Outcome::TooSlow;
      return body;
    }
    const int n = mg_read(conn, buf, sizeof buf);
    if (n <= 0)
      break;
    body.bytes.append(buf, size_t(n));
    if (body.bytes.size() > limit) {
      body.outcome = Body::Outcome::TooLarge;
      return body;
    }
  }
  // civetweb's read gives up (its request timeout, or the client closing)
  // without saying so: a body shorter than its declared length never came.
  if (info && info->content_length > 0 &&
      uint64_t(body.bytes.size()) < uint64_t(info->content_length))
    body.outcome = Body::Outcome::TooSlow;
  return body;
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  if (a.size() != b.size())
    return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i)
    diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

// A reply that is not ok: 404 when no server has the stream or the track,
// 422 for any other refusal.
int send_refusal(mg_connection* conn, const net::ReplyData& r) {
  const bool unknown = !r.has_stream || r.error.find("unknown stream") != std::string::npos ||
                       r.error.find("has no target") != std::string::npos;
  return send_error(conn, unknown ? 404 : 422, r.error);
}

// The checks every command request with a body passes, then the body
// read: 0 when it was, else the status of the refusal already sent. A
// refused body goes out through civetweb's own error reply: it marks the
// connection to be closed, where any other reply makes civetweb drain the
// rest of the declared body first, at the client's pace.
int read_command_body(mg_connection* conn, bool authorised, Body& body) {
  if (!authorised)
    return send_error(conn, 401, "a valid token is required (Authorization: Bearer <token>)");
  const char* type = mg_get_header(conn, "Content-Type");
  if (!type || std::string(type).rfind("application/json", 0) != 0)
    return send_error(conn, 400, "Content-Type must be application/json");
  body = read_body(conn, kMaxBody, kBodyDeadline);
  if (body.outcome == Body::Outcome::TooLarge) {
    mg_send_http_error(conn, 413, "body over 64 KiB");
    return 413;
  }
  if (body.outcome == Body::Outcome::TooSlow) {
    mg_send_http_error(conn, 408, "body not received in full (its Content-Length) within 5 s");
    return 408;
  }
  return 0;
}

// Sends the command and, when the answer is a yes, puts it in `out` and
// returns 0; otherwise returns the status of the reply already sent (no
// server answered: 504; a refusal: 404 or 422).
int ask(mg_connection* conn, Gateway& gateway, net::CommandData c, net::ReplyData& out) {
  const auto r = gateway.command(std::move(c));
  if (!r)
    return send_error(conn, 504, "no server answered within the command timeout");
  if (!r->ok)
    return send_refusal(conn, *r);
  out = *r;
  return 0;
}

// The host part of a Host header ("127.0.0.1:8080" → "127.0.0.1",
// "[::1]:8080" → "::1").
std::string host_name(const std::string& host) {
  if (!host.empty() && host[0] == '[') {
    const size_t end = host.find(']');
    return end == std::string::npos ? host : host.substr(1, end - 1);
  }
  return host.substr(0, host.find(':'));
}

// One WebSocket's viewer, kept as civetweb's user data of the connection.
struct WsState {
  std::shared_ptr<Viewer> viewer;
};

} // namespace

std::string default_static_root() {
  return std::string(MOTIONTRACK_SOURCE_DIR) + "/web/static";
}

HttpServer::HttpServer(const GatewayConfig& config, Gateway& gateway)
    : cfg_(config), gateway_(gateway), per_address_(config.max_connections_per_address),
      static_root_(config.static_root.empty() ? default_static_root() : config.static_root) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(std::filesystem::path(static_root_) / "index.html", ec))
    throw std::runtime_error("web: static_root " + static_root_ + " has no index.html");
  mg_init_library(0);
  const bool v6 = cfg_.address.find(':') != std::string::npos;
  const std::string listen =
      (v6 ? "[" + cfg_.address + "]" : cfg_.address) + ":" + std::to_string(cfg_.port);
  // A thread per WebSocket (civetweb holds each one's read loop), and
  // spare ones for plain requests and for sockets that never send one.
  const std::string threads = std::to_string(cfg_.max_viewers + kSpareWorkers);
  const char* options[] = {"listening_ports", listen.c_str(), "num_threads", threads.c_str(),
                           // A request's head and body come at once from a real
                           // client; a slow one holds a worker at most this long
                           // per read (civetweb also drains an unread body), and
                           // a body at most kBodyDeadline in all.
                           "request_timeout_ms", "1000",
                           // A viewer sends little: ping it instead of closing
                           // the socket when it has been quiet this long.
                           "websocket_timeout_ms", "5000", "enable_websocket_ping_pong", "yes",
                           // No CORS grant, ever: civetweb's defaults ("*")
                           // would answer another site's preflight with
                           // permission to post here.
                           "access_control_allow_origin", "", "access_control_allow_methods", "",
                           "access_control_allow_headers", "",
                           // Paths are percent-decoded here (request_path), so
                           // that "%00" reaches the checks as a NUL instead of
                           // ending civetweb's C string ("/index.html%00.js"
                           // served index.html).
                           "decode_url", "no", nullptr};
  mg_callbacks callbacks{};
  callbacks.connection_closed = &HttpServer::on_connection_closed;
  callbacks.begin_request = &HttpServer::on_begin_request;
  ctx_ = mg_start(&callbacks, this, options);
  if (!ctx_)
    throw std::runtime_error("web: cannot listen on " + listen +
                             " (in use, or not an address of this machine)");
  mg_server_port ports[1];
  if (mg_get_server_ports(ctx_, 1, ports) >= 1)
    port_ = ports[0].port;
  mg_set_request_handler(ctx_, "/api/", &HttpServer::on_api, this);
  mg_set_request_handler(ctx_, "/", &HttpServer::on_static, this);
  mg_set_websocket_handler(ctx_, "/ws", &HttpServer::on_ws_connect, &HttpServer::on_ws_ready,
                           &HttpServer::on_ws_data, &HttpServer::on_ws_close, this);
}

// The server from a connection's context (mg_start's user data).
static HttpServer* server_of(const mg_connection* conn) {
  return static_cast<HttpServer*>(mg_get_user_data(mg_get_context(conn)));
}

void HttpServer::on_connection_closed(const mg_connection* conn) {
  server_of(conn)->per_address_.closed(conn);
}

// Every request (WebSocket upgrades too) before civetweb's handlers: a
// connection is counted from its first request (civetweb gives no address
// before one), and one past its address's limit is answered 503 and closed.
int HttpServer::on_begin_request(mg_connection* conn) {
  HttpServer* s = server_of(conn);
  const mg_request_info* ri = mg_get_request_info(conn);
  if (s->per_address_.opened(conn, ri ? ri->remote_addr : ""))
    return 0; // civetweb goes on to the handlers
  mg_send_http_error(conn, 503, "more than %d connections from this address",
                     s->cfg_.max_connections_per_address);
  return 503;
}

HttpServer::~HttpServer() {
  if (ctx_)
    mg_stop(ctx_); // closes every WebSocket (their close handlers run) and joins
}

bool HttpServer::authorised(mg_connection* conn) const {
  if (!cfg_.require_token)
    return true;
  std::string given;
  if (const char* h = mg_get_header(conn, "Authorization")) {
    const std::string v = h;
    if (v.rfind("Bearer ", 0) == 0)
      given = v.substr(7);
  } else if (const char* t = mg_get_header(conn, "X-MotionTrack-Token")) {
    given = t;
  }
  return !given.empty() && constant_time_equal(given, cfg_.token);
}

// On loopback, a request must name a loopback host: a page of another site
// whose name was made to resolve to 127.0.0.1 (DNS rebinding) is then
// refused, although the browser thinks it same-origin.
bool HttpServer::host_allowed(const mg_connection* conn) const {
  if (!is_loopback_address(cfg_.address))
    return true; // reachable from the network anyway; control needs the token
  const char* host = mg_get_header(conn, "Host");
  return host && is_loopback_address(host_name(host));
}

// A browser's WebSocket is not bound by the same-origin policy: without
// this check any page the operator visits could watch the streams. A
// client that sends no Origin (not a browser) is let through.
bool HttpServer::origin_allowed(const mg_connection* conn) const {
  const char* origin = mg_get_header(conn, "Origin");
  const char* host = mg_get_header(conn, "Host");
  if (!origin)
    return true;
  if (!host)
    return false;
  std::string o = origin;
  for (const char* scheme : {"http://", "https://"})
    if (o.rfind(scheme, 0) == 0)
      o = o.substr(std::strlen(scheme));
  const std::string h = host;
  if (o == h)
    return true;
  // A Host without a port (some clients leave it out) names the host only.
  return h.find(':') == std::string::npos || (!h.empty() && h[0] == '[' && h.back() == ']')
             ? host_name(o) == host_name(h)
             : false;
}

int HttpServer::on_static(mg_connection* conn, void* self) {
  auto* s = static_cast<HttpServer*>(self);
  if (!s->host_allowed(conn))
    return send(conn, 403, "text/plain; charset=utf-8", "Host not allowed\n");
  const mg_request_info* req = mg_get_request_info(conn);
  const std::string method = req->request_method;
  if (method != "GET" && method != "HEAD")
    return send_error(conn, 405, "only GET and HEAD for files", "Allow: GET, HEAD\r\n");
  const StaticLookup found = find_static(s->static_root_, request_path(req));
  if (found.result == StaticLookup::BadPath)
    return send(conn, 400, "text/plain; charset=utf-8", "bad path: " + found.why + "\n");
  const std::string type = found.result == StaticLookup::Ok ? content_type(found.file) : "";
  if (found.result != StaticLookup::Ok || type.empty())
    return send(conn, 404, "text/plain; charset=utf-8", "not found\n");
  std::ifstream in(found.file, std::ios::binary);
  std::stringstream body;
  body << in.rdbuf();
  // The page talks only to this origin: its own WebSocket and API.
  return send(conn, 200, type, body.str(),
              "Content-Security-Policy: default-src 'self'; img-src 'self' blob: data:; "
              "connect-src 'self'; frame-ancestors 'none'\r\n");
}

int HttpServer::on_api(mg_connection* conn, void* self) {
  try {
    return static_cast<HttpServer*>(self)->api(conn);
  } catch (const std::exception& e) {
    return send_error(conn, 500, std::string("gateway: ") + e.what());
  }
}

// What a route's handler is given: the connection, the path's segments,
// the stream segment (checked), and the body of a route that takes one.
struct HttpServer::Request {
  mg_connection* conn = nullptr;
  std::vector<std::string> parts;
  std::string stream;
  Body body;
};

// The API, one row a route: method, path (":stream" and ":track" stand for
// a segment), what is checked before the handler (the token; the token and a
// JSON body read within its bounds), and the handler.
struct HttpServer::Route {
  enum class Needs { Nothing, Token, TokenAndBody };
  const char* method;
  std::vector<std::string_view> pattern;
  Needs needs;
  int (HttpServer::*handler)(const Request&);
};

const std::vector<HttpServer::Route>& HttpServer::routes() {
  using N = Route::Needs;
  static const std::vector<Route> table = {
      {"GET", {"api", "gateway"}, N::Nothing, &HttpServer::gateway_info},
      {"GET", {"api", "streams"}, N::Nothing, &HttpServer::list_streams},
      {"POST", {"api", "streams"}, N::TokenAndBody, &HttpServer::add_stream},
      {"DELETE", {"api", "streams", ":stream"}, N::Token, &HttpServer::remove_stream},
      {"GET", {"api", "streams", ":stream", "tracks"}, N::Nothing, &HttpServer::list_tracks},
      {"POST", {"api", "streams", ":stream", "targets"}, N::TokenAndBody, &HttpServer::add_target},
      {"DELETE",
       {"api", "streams", ":stream", "targets", ":track"},
       N::Token,
       &HttpServer::remove_target},
  };
  return table;
}

namespace {
bool matches(const std::vector<std::string_view>& pattern, const std::vector<std::string>& parts) {
  if (pattern.size() != parts.size())
    return false;
  for (size_t i = 0; i < parts.size(); ++i)
    if (pattern[i][0] != ':' && pattern[i] != parts[i])
      return false;
  return true;
}
} // namespace

int HttpServer::api(mg_connection* conn) {
  if (!host_allowed(conn))
    return send_error(conn, 403, "Host not allowed (the gateway answers only to a loopback name)");
  const mg_request_info* req = mg_get_request_info(conn);
  const std::string method = req->request_method;
  // A request that changes something must come from the page's own origin
  // (or from a client that is no browser and sends none): another site's
  // page the operator has open cannot add or remove targets.
  if (method != "GET" && method != "HEAD" && !origin_allowed(conn))
    return send_error(conn, 403, "cross-origin request refused (Origin is not this gateway)");
  const std::string path = request_path(req);
  if (path.find('\0') != std::string::npos)
    return send_error(conn, 400, "NUL in path");
  Request q;
  q.conn = conn;
  q.parts = split_path(path);
  const Route* route = nullptr;
  std::string allowed;
  bool names_a_stream = false;
  for (const Route& r : routes()) {
    if (!matches(r.pattern, q.parts))
      continue;
    allowed += (allowed.empty() ? "" : ", ") + std::string(r.method);
    if (method == r.method)
      route = &r;
    for (size_t i = 0; i < r.pattern.size(); ++i)
      if (r.pattern[i] == ":stream")
        q.stream = q.parts[i], names_a_stream = true;
  }
  if (allowed.empty())
    return send_error(conn, 404, "no such API path: " + net::printable(path));
  if (names_a_stream)
    if (const std::string why = net::text_problem(q.stream, net::kMaxStreamIdLength); !why.empty())
      return send_error(conn, 400, "stream id " + why);
  if (!route)
    return send_error(conn, 405, allowed + " only", "Allow: " + allowed + "\r\n");
  if (route->needs == Route::Needs::Token && !authorised(conn))
    return send_error(conn, 401, "a valid token is required (Authorization: Bearer <token>)");
  if (route->needs == Route::Needs::TokenAndBody)
    if (const int refused = read_command_body(conn, authorised(conn), q.body))
      return refused;
  return (this->*route->handler)(q);
}

int HttpServer::gateway_info(const Request& q) {
  const auto c = gateway_.counters();
  const auto heap = net::heap_use();
  return send_json(q.conn, 200,
                   {{"viewers", gateway_.viewers()},
                    {"frames", c.frames},
                    {"pictures", c.pictures},
                    {"pictures_sent", c.pictures_sent},
                    {"pictures_replaced", c.pictures_replaced},
                    {"texts_sent", c.texts_sent},
                    {"texts_dropped", c.texts_dropped},
                    {"heap_in_use_bytes", heap.in_use},
                    {"heap_free_kept_bytes", heap.free_kept},
                    {"dds_config", gateway_.dds_config()},
                    {"token_required", cfg_.require_token}});
}

int HttpServer::list_streams(const Request& q) {
  json list = json::array();
  for (const auto& s : gateway_.streams())
    list.push_back(net::status_to_json(s));
  return send_json(q.conn, 200, {{"streams", std::move(list)}});
}

// A camera added to a running server (add-stream).
int HttpServer::add_stream(const Request& q) {
  auto parsed = parse_add_stream(q.body.bytes);
  if (const auto* why = std::get_if<std::string>(&parsed))
    return send_error(q.conn, 400, *why);
  net::ReplyData r;
  if (const int refused = ask(q.conn, gateway_, std::move(std::get<net::CommandData>(parsed)), r))
    return refused;
  return send_json(q.conn, 201, {{"ok", true}, {"server", r.server}});
}

namespace {
net::CommandData about(net::CommandKind kind, const std::string& stream) {
  net::CommandData c;
  c.kind = kind;
  c.stream_id = stream;
  return c;
}
} // namespace

// A camera stopped and forgotten by its server (remove-stream).
int HttpServer::remove_stream(const Request& q) {
  net::ReplyData r;
  if (const int refused = ask(q.conn, gateway_, about(net::CommandKind::RemoveStream, q.stream), r))
    return refused;
  // 202: the server took it and the stream is going, but its last frames
  // had not drained when it answered (the note says so).
  if (!r.note.empty())
    return send_json(q.conn, 202,
                     {{"ok", true}, {"stream", q.stream}, {"server", r.server}, {"note", r.note}});
  return send_json(q.conn, 200, {{"ok", true}, {"stream", q.stream}, {"server", r.server}});
}

int HttpServer::list_tracks(const Request& q) {
  net::ReplyData r;
  if (const int refused = ask(q.conn, gateway_, about(net::CommandKind::ListTargets, q.stream), r))
    return refused;
  json tracks = json::array();
  for (const auto& t : r.targets)
    tracks.push_back(net::track_to_json(t));
  return send_json(q.conn, 200,
                   {{"ok", true}, {"stream", q.stream}, {"tracks", std::move(tracks)}});
}

int HttpServer::add_target(const Request& q) {
  auto parsed = parse_add_target(q.body.bytes, q.stream);
  if (const auto* why = std::get_if<std::string>(&parsed))
    return send_error(q.conn, 400, *why);
  net::ReplyData r;
  if (const int refused = ask(q.conn, gateway_, std::move(std::get<net::CommandData>(parsed)), r))
    return refused;
  return send_json(q.conn, 201, {{"ok", true}, {"stream", q.stream}, {"track_id", r.track_id}});
}

int HttpServer::remove_target(const Request& q) {
  const std::string& given = q.parts[4];
  int track = 0;
  size_t used = 0;
  try {
    track = std::stoi(given, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != given.size())
    return send_error(q.conn, 400, "track id '" + net::printable(given) + "' is not an integer");
  net::CommandData c = about(net::CommandKind::RemoveTarget, q.stream);
  c.track_id = track;
  net::ReplyData r;
  if (const int refused = ask(q.conn, gateway_, std::move(c), r))
    return refused;
  return send_json(q.conn, 200, {{"ok", true}, {"stream", q.stream}, {"track_id", track}});
}

int HttpServer::on_ws_connect(const mg_connection* conn, void* self) {
  auto* s = static_cast<HttpServer*>(self);
  if (!s->host_allowed(conn) || !s->origin_allowed(conn))
    return 1; // non-zero: refused
  return s->gateway_.viewers() >= s->cfg_.max_viewers ? 1 : 0;
}

void HttpServer::on_ws_ready(mg_connection* conn, void* self) {
  auto* s = static_cast<HttpServer*>(self);
  auto* state = new WsState;
  state->viewer = s->gateway_.add_viewer([conn](bool binary, const std::string& bytes) {
    // civetweb writes the frame's header, then its payload, each giving up
    // after request_timeout_ms with what it wrote: a payload written in
    // part leaves the viewer's stream out of step, so anything short is
    // a lost viewer, never a sent message.
    const int n =
        mg_websocket_write(conn, binary ? MG_WEBSOCKET_OPCODE_BINARY : MG_WEBSOCKET_OPCODE_TEXT,
                           bytes.data(), bytes.size());
    return n > 0 && size_t(n) == (bytes.empty() ? 2 : bytes.size());
  });
  mg_set_user_connection_data(conn, state);
}

int HttpServer::on_ws_data(mg_connection* conn, int bits, char* data, size_t len, void* self) {
  auto* s = static_cast<HttpServer*>(self);
  const int opcode = bits & 0xf;
  if (opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE)
    return 0;
  auto* state = static_cast<WsState*>(mg_get_user_connection_data(conn));
  if (opcode != MG_WEBSOCKET_OPCODE_TEXT || !state)
    return 1;
  // {"subscribe": ["stream", ...], "all_tracks": false}: the streams this
  // viewer shows now (web/requests.h); a message past the limits is ignored.
  if (auto sub = parse_subscription(std::string_view(data, len)))
    s->gateway_.subscribe(state->viewer, std::move(sub->streams), sub->all_tracks);
  return 1;
}

void HttpServer::on_ws_close(const mg_connection* conn, void* self) {
  auto* s = static_cast<HttpServer*>(self);
  auto* state = static_cast<WsState*>(mg_get_user_connection_data(conn));
  if (!state)
    return;
  s->gateway_.remove_viewer(state->viewer); // joins its sender thread
  delete state;
}

} // namespace motiontrack::web
