// The web gateway: its static-file rules and config on their own, then its
// HTTP side over real sockets on 127.0.0.1 (traversal refused, types, the
// token, errors), then end to end with a server in this process (NCC
// detector, synthetic scene) on real Cyclone DDS, loopback only, on a
// domain of this process's own: the JSON API adds, lists and removes
// targets and names refusals; a WebSocket viewer gets pictures and the
// tracks of the same frames; pictures are encoded only while watched.
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>

#include <civetweb.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "http_test_client.h"
#include "net/command_server.h"
#include "net/publisher.h"
#include "pipeline/live/live_pipeline.h"
#include "server/dds_bridge.h"
#include "server/preview_sink.h"
#include "test_support.h"
#include "web/gateway.h"
#include "web/http_server.h"
#include "web/static_files.h"

namespace motiontrack {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::connect_loopback;
using test::wait_for;

// A DDS domain of this process's own: nothing another test runs can answer.
int test_domain() {
  return 1 + int(::getpid() % 200);
}

struct HttpReply {
  int status = 0;
  std::string headers, body;
};

HttpReply http(int port, const std::string& request, const char* from = nullptr) {
  HttpReply r;
  const std::string all = test::http_exchange(port, request, from);
  const size_t end = all.find("\r\n\r\n");
  if (all.rfind("HTTP/1.1 ", 0) != 0 || end == std::string::npos)
    return r;
  r.status = std::stoi(all.substr(9, 3));
  r.headers = all.substr(0, end);
  r.body = all.substr(end + 4);
  return r;
}

HttpReply get(int port, const std::string& path, const char* from = nullptr) {
  return http(port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n",
              from);
}

HttpReply send_json(int port, const std::string& method, const std::string& path,
                    const std::string& body, const std::string& extra_headers = {}) {
  return http(port, method + " " + path +
                        " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
                        "Content-Type: application/json\r\nContent-Length: " +
                        std::to_string(body.size()) + "\r\n" + extra_headers + "\r\n" + body);
}

std::string header(const HttpReply& r, const std::string& name) {
  const std::string key = "\r\n" + name + ": ";
  const size_t at = r.headers.find(key);
  if (at == std::string::npos)
    return {};
  const size_t from = at + key.size();
  return r.headers.substr(from, r.headers.find("\r\n", from) - from);
}

web::GatewayConfig gateway_config() {
  web::GatewayConfig c;
  c.port = 0;
  c.dds_domain = test_domain();
  c.command_timeout_s = 1.5;
  c.status_interval_s = 0.2;
  return c;
}

} // namespace

// ---- static files, alone ----

TEST(WebStatic, ServesFilesInsideTheRootAndRefusesEveryWayOut) {
  const fs::path root =
      motiontrack::test::scratch_dir() / ("mt-static-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "sub");
  std::ofstream(root / "index.html") << "<p>hi</p>";
  std::ofstream(root / "sub" / "a.js") << "1";
  std::ofstream(root / ".secret") << "x";
  std::ofstream(root.parent_path() / ("mt-outside-" + std::to_string(::getpid()))) << "x";
  fs::create_symlink(root.parent_path() / ("mt-outside-" + std::to_string(::getpid())),
                     root / "link.html");

  EXPECT_EQ(web::find_static(root, "/").result, web::StaticLookup::Ok);
  EXPECT_EQ(web::find_static(root, "/").file.filename(), "index.html");
  EXPECT_EQ(web::find_static(root, "/sub/a.js").result, web::StaticLookup::Ok);
  EXPECT_EQ(web::find_static(root, "/missing.js").result, web::StaticLookup::NotFound);
  for (const std::string& bad :
       std::vector<std::string>{"/../x", "/sub/../../x", "/..", "/.secret", "/sub/./a.js",
                                "/sub\\..\\..\\x", std::string("/a\0b", 4), "relative"})
    EXPECT_EQ(web::find_static(root, bad).result, web::StaticLookup::BadPath) << bad;
  // A symlink that leads out of the root is refused too.
  EXPECT_EQ(web::find_static(root, "/link.html").result, web::StaticLookup::BadPath);

  EXPECT_EQ(web::content_type("a.html"), "text/html; charset=utf-8");
  EXPECT_EQ(web::content_type("a.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(web::content_type("a.css"), "text/css; charset=utf-8");
  EXPECT_EQ(web::content_type("a.exe"), "");
  fs::remove_all(root);
  fs::remove(root.parent_path() / ("mt-outside-" + std::to_string(::getpid())));
}

// ---- config, alone ----

TEST(WebConfig, BadValuesAreRefusedWithFileLineAndKey) {
  try {
    web::parse_gateway_config("web:\n  port: 99999\n", "w.yaml");
    FAIL() << "accepted";
  } catch (const web::GatewayConfigError& e) {
    EXPECT_STREQ(e.what(), "w.yaml:2:9: web.port: 99999 is out of range [0, 65535]");
  }
  try {
    web::parse_gateway_config("web:\n  adress: 0.0.0.0\n", "w.yaml");
    FAIL() << "accepted";
  } catch (const web::GatewayConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("w.yaml:2:3: web.adress: unknown key"), std::string::npos)
        << e.what();
  }
  // A second YAML document would be ignored silently: refused.
  try {
    web::parse_gateway_config("web:\n  port: 1\n---\nweb:\n  port: 2\n", "w.yaml");
    FAIL() << "accepted two documents";
  } catch (const web::GatewayConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("w.yaml: holds more than one YAML document"), std::string::npos)
        << e.what();
  }
  // A key given twice would lose its second value silently: refused, at
  // the top level and inside a section.
  for (const char* twice : {"web:\n  port: 1\n  port: 2\n", "web:\n  port: 1\nweb:\n  port: 2\n"}) {
    try {
      web::parse_gateway_config(twice, "w.yaml");
      FAIL() << "accepted " << twice;
    } catch (const web::GatewayConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("duplicate key (first at line"), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("w.yaml:3:"), std::string::npos) << e.what();
    }
  }
  const auto c = web::parse_gateway_config("web:\n  port: 0\ndds:\n  domain: 7\n", "w.yaml");
  EXPECT_EQ(c.port, 0);
  EXPECT_EQ(c.dds_domain, 7);
}

TEST(WebConfig, ShippedFileRepeatsTheDefaults) {
  const auto c =
      web::load_gateway_config(std::string(MOTIONTRACK_SOURCE_DIR) + "/configs/web.yaml");
  const web::GatewayConfig d;
  EXPECT_EQ(c.address, d.address);
  EXPECT_EQ(c.port, d.port);
  EXPECT_EQ(c.token, d.token);
  EXPECT_EQ(c.require_token, d.require_token);
  EXPECT_EQ(c.static_root, d.static_root);
  EXPECT_EQ(c.max_viewers, d.max_viewers);
  EXPECT_EQ(c.max_connections_per_address, d.max_connections_per_address);
  EXPECT_EQ(c.viewer_queue, d.viewer_queue);
  EXPECT_DOUBLE_EQ(c.command_timeout_s, d.command_timeout_s);
  EXPECT_DOUBLE_EQ(c.status_interval_s, d.status_interval_s);
  EXPECT_EQ(c.dds_config, d.dds_config);
  EXPECT_EQ(c.dds_domain, d.dds_domain);
}

TEST(WebConfig, OffLoopbackATokenIsRequired) {
  EXPECT_TRUE(web::is_loopback_address("127.0.0.1"));
  EXPECT_TRUE(web::is_loopback_address("127.1.2.3"));
  EXPECT_TRUE(web::is_loopback_address("::1"));
  EXPECT_TRUE(web::is_loopback_address("localhost"));
  EXPECT_FALSE(web::is_loopback_address("0.0.0.0"));
  EXPECT_FALSE(web::is_loopback_address("192.168.1.10"));
  EXPECT_FALSE(web::is_loopback_address("::"));

  web::GatewayConfig open;
  open.address = "0.0.0.0";
  EXPECT_THROW(web::check_gateway_config(open), web::GatewayConfigError);
  web::GatewayConfig shortToken = open;
  shortToken.token = "abc";
  EXPECT_THROW(web::check_gateway_config(shortToken), web::GatewayConfigError);
  web::GatewayConfig ok = open;
  ok.token = "0123456789abcdef0123";
  web::check_gateway_config(ok);
  EXPECT_TRUE(ok.require_token);
  web::GatewayConfig local;
  web::check_gateway_config(local);
  EXPECT_FALSE(local.require_token);
}

// ---- HTTP, no server on the domain ----

class WebHttp : public ::testing::Test {
protected:
  void start(web::GatewayConfig c) {
    gateway = std::make_unique<web::Gateway>(c);
    server = std::make_unique<web::HttpServer>(c, *gateway);
    port = server->port();
  }
  void TearDown() override {
    server.reset();
    gateway.reset();
  }
  std::unique_ptr<web::Gateway> gateway;
  std::unique_ptr<web::HttpServer> server;
  int port = 0;
};

TEST_F(WebHttp, ThePageIsServedWithItsTypesAndTraversalIsRefused) {
  start(gateway_config());
  ASSERT_GT(port, 0);
  const HttpReply index = get(port, "/");
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(header(index, "Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(index.body.find("app.js"), std::string::npos);
  EXPECT_EQ(header(get(port, "/app.js"), "Content-Type"), "text/javascript; charset=utf-8");
  EXPECT_EQ(header(get(port, "/style.css"), "Content-Type"), "text/css; charset=utf-8");
  EXPECT_EQ(get(port, "/nothing-here.js").status, 404);

  // Every way out of web/static: CMakeLists.txt is two levels up.
  for (const std::string path :
       {"/../../CMakeLists.txt", "/%2e%2e/%2e%2e/CMakeLists.txt", "/..%2f..%2fCMakeLists.txt",
        "/%2E%2E%2F%2E%2E%2FCMakeLists.txt", "/static/../../../CMakeLists.txt",
        "/..%5c..%5cCMakeLists.txt", "/.%2e/.%2e/CMakeLists.txt", "/%252e%252e/CMakeLists.txt",
        "//etc/passwd", "/.git/config"}) {
    const HttpReply r = get(port, path);
    EXPECT_TRUE(r.status == 400 || r.status == 404) << path << " → " << r.status;
    EXPECT_EQ(r.body.find("cmake_minimum_required"), std::string::npos) << path;
    EXPECT_EQ(r.body.find("root:"), std::string::npos) << path;
  }
  // A NUL in the path is refused, not cut off: civetweb's
  // own decoding ended the string there and served index.html.
  for (const std::string path : {"/index.html%00.js", "/%00", "/api/streams%00", "/app.js%00"}) {
    const HttpReply r = get(port, path);
    EXPECT_EQ(r.status, 400) << path;
    EXPECT_EQ(r.body.find("<html"), std::string::npos) << path;
  }
  EXPECT_EQ(get(port, "/app%2Ejs").status, 200); // other escapes still decode
  EXPECT_EQ(
      http(port,
           "POST / HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\nConnection: close\r\n\r\n")
          .status,
      405);
}

TEST_F(WebHttp, OnLoopbackOnlyLoopbackNamesAndTheOwnOriginAreServed) {
  start(gateway_config());
  // DNS rebinding: another site's name resolved to 127.0.0.1.
  const std::string rebinding =
      "GET /api/streams HTTP/1.1\r\nHost: evil.example:8080\r\nConnection: close\r\n\r\n";
  EXPECT_EQ(http(port, rebinding).status, 403);
  EXPECT_EQ(http(port, "GET / HTTP/1.1\r\nHost: evil.example\r\nConnection: close\r\n\r\n").status,
            403);
  EXPECT_EQ(http(port, "GET / HTTP/1.1\r\nHost: localhost:1\r\nConnection: close\r\n\r\n").status,
            200);
  // A WebSocket from another site's page is refused; from the page's own
  // origin, or from a client that is not a browser, it is accepted.
  char err[256];
  const auto ws = [&](const char* origin) {
    mg_connection* c = mg_connect_websocket_client("127.0.0.1", port, 0, err, sizeof err, "/ws",
                                                   origin, nullptr, nullptr, nullptr);
    if (c)
      mg_close_connection(c);
    return c != nullptr;
  };
  EXPECT_FALSE(ws("http://evil.example"));
  EXPECT_TRUE(ws(("http://127.0.0.1:" + std::to_string(port)).c_str()));
  EXPECT_TRUE(ws(nullptr));
}

TEST_F(WebHttp, APIErrorsSayWhatIsWrong) {
  start(gateway_config());
  const HttpReply streams = get(port, "/api/streams");
  EXPECT_EQ(streams.status, 200);
  EXPECT_EQ(header(streams, "Content-Type"), "application/json");
  EXPECT_TRUE(json::parse(streams.body)["streams"].is_array());
  EXPECT_EQ(get(port, "/api/nothing").status, 404);
  EXPECT_EQ(send_json(port, "PUT", "/api/streams", "{}").status, 405);
  const HttpReply notJson = send_json(port, "POST", "/api/streams/s/targets", "{x:1");
  EXPECT_EQ(notJson.status, 400);
  EXPECT_NE(json::parse(notJson.body)["error"].get<std::string>().find("not JSON"),
            std::string::npos);
  // A number past a double is bad input (400), not a gateway fault (500).
  EXPECT_EQ(
      send_json(port, "POST", "/api/streams/s/targets", R"({"x":1e400,"y":2,"w":3,"h":4})").status,
      400);
  // A double that is no float (found by fuzzing the recording reader, the
  // same conversion): refused, not converted.
  const HttpReply huge =
      send_json(port, "POST", "/api/streams/s/targets", R"({"x":1e300,"y":2,"w":3,"h":4})");
  EXPECT_EQ(huge.status, 400);
  EXPECT_EQ(json::parse(huge.body)["error"], "body: 'x' is out of range: 1e+300");
  const HttpReply missing =
      send_json(port, "POST", "/api/streams/s/targets", R"({"x":1,"y":2,"w":3})");
  EXPECT_EQ(missing.status, 400);
  EXPECT_EQ(json::parse(missing.body)["error"], "body: 'h' is missing");
  const HttpReply wrongType =
      send_json(port, "POST", "/api/streams/s/targets", R"({"x":1,"y":2,"w":"3","h":4})");
  EXPECT_EQ(wrongType.status, 400);
  // A label that is not UTF-8: bad input named by its field, not a 500.
  const HttpReply notUtf8 = send_json(port, "POST", "/api/streams/s/targets",
                                      "{\"x\":1,\"y\":2,\"w\":3,\"h\":4,\"label\":\"a\xff\xfe\"}");
  EXPECT_EQ(notUtf8.status, 400);
  EXPECT_NE(json::parse(notUtf8.body)["error"].get<std::string>().find("at 'label'"),
            std::string::npos)
      << notUtf8.body;
  // Not JSON by type: refused, so that another site's form cannot post one.
  EXPECT_EQ(http(port,
                 "POST /api/streams/s/targets HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
                 "Content-Type: text/plain\r\nContent-Length: 2\r\n\r\n{}")
                .status,
            400);
  EXPECT_EQ(send_json(port, "DELETE", "/api/streams/s/targets/abc", "").status, 400);
  // A body that declares more than the limit is refused before it is read:
  // announcing 10 MB and sending 1 KB does not hold a worker waiting.
  EXPECT_EQ(http(port, "POST /api/streams/s/targets HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                       "Connection: close\r\nContent-Type: application/json\r\n"
                       "Content-Length: 10000000\r\n\r\n" +
                           std::string(1024, ' '))
                .status,
            413);
  // Labels and stream ids that would forge log lines or grow every sample.
  const HttpReply escape = send_json(port, "POST", "/api/streams/s/targets",
                                     R"({"x":1,"y":2,"w":3,"h":4,"label":"a\u001b[2Jb"})");
  EXPECT_EQ(escape.status, 400);
  EXPECT_EQ(json::parse(escape.body)["error"], "body: 'label' holds a control character (byte 1)");
  const HttpReply longLabel =
      send_json(port, "POST", "/api/streams/s/targets",
                R"({"x":1,"y":2,"w":3,"h":4,"label":")" + std::string(5000, 'x') + "\"}");
  EXPECT_EQ(longLabel.status, 400);
  EXPECT_EQ(get(port, "/api/streams/a%0Ab/tracks").status, 400);
  // A valid command with no server on this domain: a timeout, said as such.
  const HttpReply noServer =
      send_json(port, "POST", "/api/streams/s/targets", R"({"x":1,"y":2,"w":3,"h":4})");
  EXPECT_EQ(noServer.status, 504);
}

// Another site's page may not command the gateway: its preflight gets no
// CORS grant, and a post carrying its Origin is refused before it reaches
// any server.
// 200 idle TCP connections (opened, nothing sent) must not
// stall the page: it answers within 2 s while they are open.
TEST_F(WebHttp, TwoHundredIdleConnectionsDoNotStallThePage) {
  start(gateway_config());
  std::vector<int> idle;
  for (int i = 0; i < 200; ++i) {
    const int fd = connect_loopback(port, "127.0.0.2"); // another client than the page's
    ASSERT_GE(fd, 0);
    idle.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto t0 = std::chrono::steady_clock::now();
  const HttpReply r = get(port, "/");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const int fd : idle)
    ::close(fd);
  EXPECT_EQ(r.status, 200);
  EXPECT_LT(s, 2.0) << "the page took " << s << " s with 200 idle connections open";
}

// One client address gets at most its share of the
// gateway's workers (here three viewers, each holding one); past it, its
// requests are answered 503 at once while other addresses are served, and
// it is served again when its connections close.
TEST_F(WebHttp, OneAddressIsServedAtMostItsShareOfConnections) {
  web::GatewayConfig c = gateway_config();
  c.max_connections_per_address = 3;
  start(c);
  std::vector<int> held;
  for (int i = 0; i < 3; ++i) {
    const int fd = connect_loopback(port, "127.0.0.3");
    ASSERT_GE(fd, 0);
    const std::string upgrade = "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                                "Connection: Upgrade\r\nSec-WebSocket-Version: 13\r\n"
                                "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n";
    ASSERT_EQ(::send(fd, upgrade.data(), upgrade.size(), MSG_NOSIGNAL), ssize_t(upgrade.size()));
    char buf[512];
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    ASSERT_GT(n, 12);
    ASSERT_EQ(std::string(buf, 12), "HTTP/1.1 101") << "viewer " << i << " is a WebSocket";
    held.push_back(fd);
  }
  const HttpReply over = get(port, "/", "127.0.0.3");
  EXPECT_EQ(over.status, 503) << over.body;
  EXPECT_NE(over.body.find("more than 3 connections from this address"), std::string::npos)
      << over.body;
  EXPECT_EQ(get(port, "/").status, 200) << "another address is served";
  for (const int fd : held)
    ::close(fd);
  EXPECT_TRUE(wait_for([&] { return get(port, "/", "127.0.0.3").status == 200; }, 5))
      << "served again once its connections closed";
}

// A body that trickles in (a byte a second, each within
// the read timeout) is cut off at the body deadline with 408, instead of
// holding a worker for as long as the client likes.
TEST_F(WebHttp, ABodyThatTricklesInIsCutOffAtTheDeadline) {
  start(gateway_config());
  const int fd = connect_loopback(port);
  ASSERT_GE(fd, 0);
  const std::string head = "POST /api/streams/s/targets HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                           "Content-Type: application/json\r\nContent-Length: 1000\r\n"
                           "Connection: close\r\n\r\n";
  ASSERT_EQ(::send(fd, head.data(), head.size(), MSG_NOSIGNAL), ssize_t(head.size()));
  const auto t0 = std::chrono::steady_clock::now();
  std::string reply;
  std::atomic<bool> done{false};
  std::thread reader([&] {
    char buf[4096];
    for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;)
      reply.append(buf, size_t(n));
    done = true;
  });
  for (int i = 0; i < 30 && !done; ++i) {
    ::send(fd, "{", 1, MSG_NOSIGNAL);
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  ::shutdown(fd, SHUT_RDWR);
  reader.join();
  ::close(fd);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(reply.find(" 408 "), std::string::npos) << reply;
  EXPECT_LT(s, 15.0) << "the deadline is 5 s; the trickle would go on for 30";
}

// A body that stops short of its declared length (and the client waits) is
// refused with 408, not taken as the whole body once civetweb's read gives up.
TEST_F(WebHttp, ABodyShorterThanItsContentLengthIsRefused) {
  start(gateway_config());
  const int fd = connect_loopback(port);
  ASSERT_GE(fd, 0);
  const std::string body = R"({"x":10,"y":20,"w":30,"h":40,"label":"short body"})";
  const std::string head = "POST /api/streams/s/targets HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                           "Content-Type: application/json\r\nContent-Length: 60000\r\n"
                           "Connection: close\r\n\r\n";
  const std::string all = head + body;
  ASSERT_EQ(::send(fd, all.data(), all.size(), MSG_NOSIGNAL), ssize_t(all.size()));
  std::string reply;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;)
    reply.append(buf, size_t(n));
  ::close(fd);
  EXPECT_NE(reply.find(" 408 "), std::string::npos) << reply;
  EXPECT_EQ(reply.find(" 201 "), std::string::npos) << reply;
}

TEST_F(WebHttp, CrossOriginControlIsRefused) {
  start(gateway_config());
  const HttpReply pre =
      http(port, "OPTIONS /api/streams/s/targets HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                 "Origin: http://evil.example\r\nAccess-Control-Request-Method: POST\r\n"
                 "Connection: close\r\n\r\n");
  EXPECT_EQ(header(pre, "Access-Control-Allow-Origin"), "") << pre.status;
  const std::string body = R"({"x":1,"y":2,"w":3,"h":4})";
  const HttpReply post = http(
      port, "POST /api/streams/s/targets HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
            "Origin: http://evil.example\r\nContent-Type: application/json\r\nContent-Length: " +
                std::to_string(body.size()) + "\r\n\r\n" + body);
  EXPECT_EQ(post.status, 403) << post.body;
  EXPECT_EQ(header(post, "Access-Control-Allow-Origin"), "");
}

TEST_F(WebHttp, WhenATokenIsRequiredControlWithoutItIsRefused) {
  web::GatewayConfig c = gateway_config();
  c.require_token = true;
  c.token = "s3cret-token-0123456789";
  start(c);
  const std::string body = R"({"x":1,"y":2,"w":3,"h":4})";
  EXPECT_EQ(send_json(port, "POST", "/api/streams/s/targets", body).status, 401);
  EXPECT_EQ(send_json(port, "POST", "/api/streams/s/targets", body,
                      "Authorization: Bearer wrong-token-0123456789\r\n")
                .status,
            401);
  EXPECT_EQ(send_json(port, "DELETE", "/api/streams/s/targets/1", "").status, 401);
  // With it, the command goes through (and times out: no server here).
  EXPECT_EQ(send_json(port, "POST", "/api/streams/s/targets", body,
                      "Authorization: Bearer s3cret-token-0123456789\r\n")
                .status,
            504);
  EXPECT_EQ(send_json(port, "DELETE", "/api/streams/s/targets/1", "",
                      "X-MotionTrack-Token: s3cret-token-0123456789\r\n")
                .status,
            504);
  // Viewing needs no token.
  EXPECT_EQ(get(port, "/api/streams").status, 200);
  EXPECT_EQ(get(port, "/").status, 200);
}

// ---- end to end, with a server in this process ----

namespace {

struct InProcessServer {
  // With a name, it takes cameras at runtime too (its state file in /tmp).
  explicit InProcessServer(const std::string& id, const std::string& name = {}) {
    StreamParams s;
    s.id = id;
    s.source.uri = "synthetic";
    s.source.realtime = true;
    s.source.loop = true;
    s.source.synthetic.frames = 200;
    s.source.synthetic.targets = 1;
    const SyntheticScene scene(s.source.synthetic);
    for (const Box& b : scene.truth(0))
      s.targets.push_back({b, "walker"});
    LivePipelineParams lp;
    lp.workers = 1;
    DetectorParams d;
    d.kind = DetectorKind::Ncc;
    pipeline = std::make_unique<LivePipeline>(lp, TrackerParams::variant("full"), d,
                                              std::vector<StreamParams>{s});
    participant = std::make_unique<net::Participant>("", uint32_t(test_domain()));
    auto publisher = std::make_shared<net::Publisher>(*participant);
    pipeline->add_sink(std::make_shared<DdsTrackSink>(publisher));
    PreviewConfig pc;
    // 5 pictures a second: under ThreadSanitizer the pipeline itself may
    // publish only about 10 frames a second, and the all_tracks check needs
    // frames that have no picture.
    pc.fps = 5;
    preview_writers = std::make_shared<net::PreviewPublisher>(*participant);
    previews = std::make_shared<PreviewSink>(preview_writers, pc);
    pipeline->add_sink(previews);
    if (!name.empty()) {
      state_file = motiontrack::test::scratch_dir() / (name + ".streams.yaml");
      std::filesystem::remove(state_file);
      runtime = std::make_unique<RuntimeStreams>(state_file.string(), "/tmp");
    }
    target = std::make_unique<CommandTarget>(CommandTarget{*pipeline, name, runtime.get(), "/tmp"});
    commands = std::make_unique<net::CommandServer>(
        *participant, [this](const net::CommandData& c) { return handle_command(*target, c); });
    pipeline->start(); // before status(): the captures exist from here
    status_thread = std::thread([this, publisher] {
      while (!stopping) {
        publisher->publish_statuses([this] {
          std::vector<net::StatusData> out;
          for (const auto& st : pipeline->status())
            out.push_back(to_net(st));
          return out;
        });
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
  }
  ~InProcessServer() {
    stopping = true;
    status_thread.join();
    commands.reset();
    pipeline->stop();
    previews->stop();
    if (!state_file.empty())
      std::filesystem::remove(state_file);
  }
  std::filesystem::path state_file;
  std::unique_ptr<RuntimeStreams> runtime;
  std::unique_ptr<CommandTarget> target;
  std::unique_ptr<LivePipeline> pipeline;
  std::unique_ptr<net::Participant> participant;
  std::shared_ptr<net::PreviewPublisher> preview_writers;
  std::shared_ptr<PreviewSink> previews;
  std::unique_ptr<net::CommandServer> commands;
  std::atomic<bool> stopping{false};
  std::thread status_thread;
};

// A WebSocket viewer (civetweb's client): what it received, by kind.
struct WsViewer {
  std::mutex mu;
  std::map<int64_t, json> tracks; // seq → tracks message
  std::vector<json> pictures;     // preview headers
  std::vector<size_t> jpeg_sizes;
  int statuses = 0;
  mg_connection* conn = nullptr;

  static int on_data(mg_connection*, int bits, char* data, size_t len, void* self) {
    auto* v = static_cast<WsViewer*>(self);
    const int op = bits & 0xf;
    std::lock_guard lock(v->mu);
    if (op == MG_WEBSOCKET_OPCODE_TEXT) {
      const json j = json::parse(std::string(data, len));
      if (j["type"] == "tracks")
        v->tracks[j["seq"].get<int64_t>()] = j;
      else if (j["type"] == "status")
        ++v->statuses;
    } else if (op == MG_WEBSOCKET_OPCODE_BINARY && len > 4) {
      const uint32_t n = uint8_t(data[0]) | uint8_t(data[1]) << 8 | uint8_t(data[2]) << 16 |
                         uint32_t(uint8_t(data[3])) << 24;
      v->pictures.push_back(json::parse(std::string(data + 4, n)));
      v->jpeg_sizes.push_back(len - 4 - n);
    }
    return 1;
  }
  static void on_close(const mg_connection*, void*) {}

  bool open(int port) {
    char err[256] = {0};
    conn = mg_connect_websocket_client("127.0.0.1", port, 0, err, sizeof err, "/ws", nullptr,
                                       &WsViewer::on_data, &WsViewer::on_close, this);
    return conn != nullptr;
  }
  void subscribe(const std::string& stream, bool all_tracks = false) {
    const std::string m = json{
        {"subscribe", stream.empty() ? json::array() : json::array({stream})},
        {"all_tracks",
         all_tracks}}.dump();
    mg_websocket_client_write(conn, MG_WEBSOCKET_OPCODE_TEXT, m.data(), m.size());
  }
  size_t picture_count() {
    std::lock_guard lock(mu);
    return pictures.size();
  }
  ~WsViewer() {
    if (conn)
      mg_close_connection(conn);
  }
};

} // namespace

// Hostile subscriptions are bounded where they enter: a 100 000-character
// stream id, or 20 000 ids in one message, are ignored, and the gateway
// goes on serving (they crashed it before: a DDS topic name too long, and
// 20 000 readers).
TEST(WebHostile, OversizedSubscriptionsAreIgnored) {
  web::GatewayConfig c = gateway_config();
  web::Gateway gateway(c);
  web::HttpServer http_server(c, gateway);
  WsViewer viewer;
  ASSERT_TRUE(viewer.open(http_server.port()));
  viewer.subscribe(std::string(100000, 'x'));
  json many = json::array();
  for (int i = 0; i < 20000; ++i)
    many.push_back("id" + std::to_string(i));
  const std::string m = json{{"subscribe", many}}.dump();
  mg_websocket_client_write(viewer.conn, MG_WEBSOCKET_OPCODE_TEXT, m.data(), m.size());
  viewer.subscribe("a-fine-id"); // a fair one after them still works
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const HttpReply r = get(http_server.port(), "/api/gateway");
  EXPECT_EQ(r.status, 200) << r.body;
  const json g = json::parse(r.body);
  EXPECT_TRUE(g["heap_in_use_bytes"].is_number_unsigned()) << r.body;
  EXPECT_TRUE(g["heap_free_kept_bytes"].is_number_unsigned()) << r.body;
}

TEST(WebEndToEnd, TheAPIAddsListsAndRemovesTargetsAndNamesRefusals) {
  const std::string id = "web-api-" + std::to_string(::getpid());
  InProcessServer server(id);
  web::GatewayConfig c = gateway_config();
  web::Gateway gateway(c);
  web::HttpServer http_server(c, gateway);
  const int port = http_server.port();
  ASSERT_TRUE(wait_for(
      [&] {
        const json j = json::parse(get(port, "/api/streams").body);
        // Live, and with a first frame (a target needs its size): the
        // first frame comes a little after "live", later under TSan.
        for (const auto& s : j["streams"])
          if (s["id"] == id && s["state"] == "live" && s["width"].get<int>() > 0)
            return true;
        return false;
      },
      15))
      << "the stream never appeared live with a frame in GET /api/streams";

  const HttpReply added = send_json(port, "POST", "/api/streams/" + id + "/targets",
                                    R"({"x":100,"y":120,"w":60,"h":50,"label":"van"})");
  ASSERT_EQ(added.status, 201) << added.body;
  const int track = json::parse(added.body)["track_id"];
  EXPECT_GT(track, 1); // the config's target is 1

  bool listed = false;
  std::string last;
  ASSERT_TRUE(wait_for(
      [&] {
        const HttpReply l = get(port, "/api/streams/" + id + "/tracks");
        last = l.body;
        const json j = json::parse(l.body);
        for (const auto& t : j["tracks"])
          listed |= t["id"] == track && t["label"] == "van";
        return listed;
      },
      5))
      << last;

  const HttpReply outside = send_json(port, "POST", "/api/streams/" + id + "/targets",
                                      R"({"x":700,"y":500,"w":200,"h":200})");
  EXPECT_EQ(outside.status, 422);
  EXPECT_NE(json::parse(outside.body)["error"].get<std::string>().find("not inside"),
            std::string::npos)
      << outside.body;
  const HttpReply unknown = send_json(port, "POST", "/api/streams/no-such-stream/targets",
                                      R"({"x":1,"y":1,"w":5,"h":5})");
  EXPECT_EQ(unknown.status, 404) << unknown.body;

  EXPECT_EQ(
      send_json(port, "DELETE", "/api/streams/" + id + "/targets/" + std::to_string(track), "")
          .status,
      200);
  const HttpReply again =
      send_json(port, "DELETE", "/api/streams/" + id + "/targets/" + std::to_string(track), "");
  EXPECT_EQ(again.status, 404) << again.body;
}

// Cameras at runtime through the gateway: POST
// /api/streams reaches the server named in the body, DELETE takes the
// camera away, and GET /api/streams follows both.
TEST(WebEndToEnd, TheAPIAddsAndRemovesCamerasAndNamesRefusals) {
  const std::string id = "web-cam-" + std::to_string(::getpid());
  const std::string name = "web-srv-" + std::to_string(::getpid());
  InProcessServer server(id, name);
  web::GatewayConfig c = gateway_config();
  web::Gateway gateway(c);
  web::HttpServer http_server(c, gateway);
  const int port = http_server.port();
  const auto listed = [&](const std::string& stream) {
    const json j = json::parse(get(port, "/api/streams").body);
    for (const auto& s : j["streams"])
      if (s["id"] == stream)
        return true;
    return false;
  };
  ASSERT_TRUE(wait_for([&] { return listed(id); }, 15));

  const std::string added_id = id + "-added";
  HttpReply r = send_json(port, "POST", "/api/streams",
                          json{{"server", name}, {"id", added_id}, {"uri", "synthetic"}}.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(json::parse(r.body)["server"], name);
  EXPECT_TRUE(wait_for([&] { return listed(added_id); }, 15)) << "the added camera is listed";
  // The entry is read by the server's config rules, and their message comes back.
  r = send_json(port, "POST", "/api/streams",
                json{{"server", name}, {"entry", "id: x\nuri: synthetic\nframerate: 5\n"}}.dump());
  EXPECT_EQ(r.status, 422) << r.body;
  EXPECT_NE(r.body.find("stream.framerate: unknown key"), std::string::npos) << r.body;
  r = send_json(port, "POST", "/api/streams", R"({"id":"x","uri":"synthetic"})");
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_NE(r.body.find("'server' is missing"), std::string::npos) << r.body;
  r = send_json(port, "POST", "/api/streams",
                json{{"server", "nobody"}, {"id", "x"}, {"uri", "synthetic"}}.dump());
  EXPECT_EQ(r.status, 404) << r.body; // no server of that name

  r = send_json(port, "DELETE", "/api/streams/" + added_id, "");
  // 202 when its last frames had not drained within the server's second
  // (a loaded machine); either way it goes.
  ASSERT_TRUE(r.status == 200 || r.status == 202) << r.status << " " << r.body;
  EXPECT_TRUE(wait_for([&] { return !listed(added_id); }, 15)) << "a removed camera goes";
  EXPECT_TRUE(listed(id)) << "and the other stays";
  EXPECT_TRUE(wait_for([&] { return server.preview_writers->writers() == 1; }, 15))
      << "with its preview writer (" << server.preview_writers->writers() << " left)";
  EXPECT_EQ(send_json(port, "DELETE", "/api/streams/" + added_id, "").status, 404);
}

TEST(WebEndToEnd, AViewerGetsPicturesWithTheirFramesTracksAndOnlyWhileWatching) {
  const std::string id = "web-ws-" + std::to_string(::getpid());
  InProcessServer server(id);
  web::GatewayConfig c = gateway_config();
  web::Gateway gateway(c);
  web::HttpServer http_server(c, gateway);
  ASSERT_TRUE(wait_for(
      [&] {
        for (const auto& s : gateway.streams())
          if (s.stream_id == id && s.processed > 5)
            return true;
        return false;
      },
      15));
  // Nobody watches yet: no picture is encoded.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(server.previews->counters().published, 0u);

  WsViewer viewer;
  ASSERT_TRUE(viewer.open(http_server.port()));
  viewer.subscribe(id);
  ASSERT_TRUE(wait_for([&] { return viewer.picture_count() >= 10; }, 15))
      << "pictures: " << viewer.picture_count();
  {
    std::lock_guard lock(viewer.mu);
    EXPECT_GT(viewer.statuses, 0);
    int matched = 0;
    for (size_t i = 0; i < viewer.pictures.size(); ++i) {
      const json& p = viewer.pictures[i];
      EXPECT_EQ(p["stream"], id);
      EXPECT_EQ(p["width"], 640);
      EXPECT_EQ(p["source_width"], 640);
      EXPECT_GT(viewer.jpeg_sizes[i], 1000u);
      EXPECT_LE(p["capture_ms"].get<double>(), p["gateway_ms"].get<double>());
      // The frame's own tracks came before its picture.
      matched += viewer.tracks.count(p["seq"].get<int64_t>()) ? 1 : 0;
    }
    EXPECT_GE(matched, int(viewer.pictures.size()) - 1);
    EXPECT_GE(gateway.counters().pictures_sent, viewer.pictures.size());
    // A picture's tracks are text messages too, and counted as sent.
    EXPECT_GE(gateway.counters().texts_sent, viewer.tracks.size());
    // By default only the frames with a picture have their tracks sent.
    EXPECT_LE(viewer.tracks.size(), viewer.pictures.size() + 2);
    viewer.tracks.clear();
    viewer.pictures.clear();
  }
  // all_tracks: every frame's tracks, with a picture or not. Counted, not
  // timed: each frame the gateway takes from DDS while the subscription
  // holds reaches the viewer as a tracks message or is counted as dropped
  // (a ratio of tracks to pictures would depend on the machine's speed).
  viewer.subscribe(id, true);
  const auto tracks_received = [&] {
    std::lock_guard lock(viewer.mu);
    return viewer.tracks.size();
  };
  ASSERT_TRUE(wait_for([&] { return tracks_received() > 0; }, 15)); // the subscription holds
  const web::Gateway::Counters before = gateway.counters();
  const size_t tracks_before = tracks_received();
  ASSERT_TRUE(wait_for([&] { return viewer.picture_count() >= 10; }, 15));
  const uint64_t frames = gateway.counters().frames - before.frames;
  const auto accounted = [&] {
    return tracks_received() - tracks_before +
           (gateway.counters().texts_dropped - before.texts_dropped);
  };
  EXPECT_GT(frames, 0u);
  // The frames in flight at the end arrive in their time.
  EXPECT_TRUE(wait_for([&] { return accounted() + 1 >= frames; }, 10))
      << accounted() << " tracks messages received or dropped for " << frames << " frames";
  // Unsubscribed: the reader goes, the server stops encoding.
  viewer.subscribe("");
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  const uint64_t after = server.previews->counters().published;
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  EXPECT_EQ(server.previews->counters().published, after);
}

} // namespace motiontrack

namespace motiontrack {

TEST(WebEndToEnd, AStreamWhoseServerIsKilledIsShownAsServerLost) {
  // The real server in its own process, killed without a chance to say
  // goodbye: its status writer's liveliness lapses (1 s) and the gateway
  // reports the stream's server lost instead of a stale "live".
  const std::string id = "web-lost-" + std::to_string(::getpid());
  const std::string cfg = (motiontrack::test::scratch_dir() / (id + ".yaml")).string();
  std::ofstream(cfg) << "metrics:\n  enabled: false\ndetector:\n  kind: ncc\n"
                        "dds:\n  liveliness_s: 1\n  domain: "
                     << test_domain()
                     << "\n  preview:\n    enabled: false\nserver:\n  log_interval_s: 0\n"
                        "streams:\n  - id: "
                     << id
                     << "\n    uri: synthetic\n    realtime: true\n"
                        "    loop: true\n    synthetic:\n      track_targets: true\n";
  web::GatewayConfig c = gateway_config();
  web::Gateway gateway(c);
  const auto state = [&] {
    for (const auto& s : gateway.streams())
      if (s.stream_id == id)
        return s.state;
    return std::string("(not listed)");
  };
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::freopen("/dev/null", "w", stdout);
    ::execl(MOTIONTRACK_SERVER_BIN, MOTIONTRACK_SERVER_BIN, "--config", cfg.c_str(), nullptr);
    std::_Exit(127);
  }
  const bool live = wait_for([&] { return state() == "live"; }, 30);
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  fs::remove(cfg);
  ASSERT_TRUE(live) << state();
  EXPECT_TRUE(wait_for([&] { return state() == "server lost"; }, 10)) << state();
}

} // namespace motiontrack
