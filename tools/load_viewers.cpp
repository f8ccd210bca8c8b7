// motiontrack-web-load: N WebSocket viewers of one stream (or of several:
// --stream repeated, every viewer subscribed to all) on a gateway, for the
// viewer benchmarks (scripts/benchmark-web.sh, scripts/benchmark-lab-fanout.sh). For `seconds` it
// counts what each viewer receives and how late (capture to receipt), and reads, over the same
// window, the stream's processed-frame counter (through the gateway's /api/streams: the pipeline's
// fps) and the CPU time of the processes named by --pid (the gateway, the server). Prints one JSON
// object. With 0 viewers it measures the same things with nobody watching.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <civetweb.h>
#include <nlohmann/json.hpp>

#include "web/json_codec.h"

using nlohmann::json;

namespace {

struct Viewer {
  std::mutex mu;
  uint64_t pictures = 0, texts = 0, bytes = 0;
  uint64_t unreadable = 0;                // texts that are not JSON: a stream out of step
  std::vector<double> latency_ms;         // capture to receipt, per picture
  std::map<std::string, uint64_t> frames; // tracks messages, by stream
  bool closed = false;
  mg_connection* conn = nullptr;
};

int on_data(mg_connection* conn, int bits, char* data, size_t len, void* user) {
  auto* v = static_cast<Viewer*>(user);
  const int op = bits & 0xf;
  // The gateway pings a viewer that has sent nothing for 5 s and closes it
  // after 5 unanswered pings; a browser answers them itself, civetweb's
  // client passes them here (a load that did not answer lost every viewer
  // about 30 s in).
  if (op == MG_WEBSOCKET_OPCODE_PING) {
    mg_websocket_client_write(conn, MG_WEBSOCKET_OPCODE_PONG, data, len);
    return 1;
  }
  const double now = motiontrack::web::wall_ms_now();
  std::lock_guard lock(v->mu);
  v->bytes += len;
  if (op == MG_WEBSOCKET_OPCODE_BINARY && len > 4) {
    const uint32_t n = uint8_t(data[0]) | uint8_t(data[1]) << 8 | uint8_t(data[2]) << 16 |
                       uint32_t(uint8_t(data[3])) << 24;
    if (n + 4 <= len) {
      const json h = json::parse(std::string(data + 4, n), nullptr, false);
      if (h.is_object() && h.contains("capture_ms"))
        v->latency_ms.push_back(now - h["capture_ms"].get<double>());
    }
    ++v->pictures;
  } else if (op == MG_WEBSOCKET_OPCODE_TEXT) {
    ++v->texts;
    const json m = json::parse(std::string(data, len), nullptr, false);
    if (m.is_discarded())
      ++v->unreadable;
    if (m.is_object() && m.value("type", "") == "tracks" && m.contains("stream") &&
        m["stream"].is_string())
      ++v->frames[m["stream"].get<std::string>()];
  }
  return 1;
}

void on_close(const mg_connection*, void* user) {
  auto* v = static_cast<Viewer*>(user);
  std::lock_guard lock(v->mu);
  v->closed = true;
}

// CPU seconds (user + system) of a process so far.
double cpu_seconds(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string all((std::istreambuf_iterator<char>(in)), {});
  const size_t close = all.rfind(')');
  if (close == std::string::npos)
    return 0;
  std::istringstream rest(all.substr(close + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14)
      utime = std::stod(field);
    if (i == 15)
      stime = std::stod(field);
  }
  return (utime + stime) / double(sysconf(_SC_CLK_TCK));
}

std::string http_get(int port, const std::string& path) {
  char err[256];
  const std::string req =
      "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  mg_connection* c = mg_download("127.0.0.1", port, 0, err, sizeof err, "%s", req.c_str());
  if (!c)
    return {};
  std::string body;
  char buf[4096];
  for (int n; (n = mg_read(c, buf, sizeof buf)) > 0;)
    body.append(buf, size_t(n));
  mg_close_connection(c);
  return body;
}

// The stream's processed-frame counter: from the server's /metrics when
// its port is given (exact, read live), else from the gateway's
// /api/streams (as fresh as the last status, about a second).
std::optional<uint64_t> processed(int gateway_port, int metrics_port, const std::string& stream) {
  if (metrics_port > 0) {
    const std::string text = http_get(metrics_port, "/metrics");
    const std::string key = "motiontrack_frames_processed_total{stream=\"" + stream + "\"} ";
    const size_t at = text.find(key);
    if (at == std::string::npos)
      return std::nullopt;
    return std::stoull(text.substr(at + key.size()));
  }
  const json j = json::parse(http_get(gateway_port, "/api/streams"), nullptr, false);
  if (!j.is_object())
    return std::nullopt;
  for (const auto& s : j["streams"])
    if (s["id"] == stream)
      return s["processed"].get<uint64_t>();
  return std::nullopt;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty())
    return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size())))];
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"N WebSocket viewers of one stream on a MotionTrack web gateway"};
  int port = 8080, viewers = 1, metrics_port = 0;
  double seconds = 20, warmup = 3;
  std::vector<std::string> streams;
  std::vector<int> pids;
  app.add_option("--port", port, "the gateway's port (on 127.0.0.1)")->required();
  app.add_option("--stream", streams, "a stream to watch (repeat for several)")->required();
  app.add_option("-n,--viewers", viewers, "WebSocket viewers (0: none)")
      ->check(CLI::Range(0, 1000));
  app.add_option("--seconds", seconds, "measured window");
  app.add_option("--warmup", warmup, "seconds after connecting, before the window");
  app.add_option("--metrics-port", metrics_port,
                 "the server's /metrics port (for the pipeline's fps)");
  app.add_option("--pid", pids, "processes whose CPU time is measured over the window");
  bool all_tracks = false;
  app.add_flag("--all-tracks", all_tracks,
               "every frame's tracks (default: as the page, the tracks of frames with a picture)");
  CLI11_PARSE(app, argc, argv);
  mg_init_library(0);

  std::vector<std::unique_ptr<Viewer>> vs;
  const std::string subscribe = json{{"subscribe", streams}, {"all_tracks", all_tracks}}.dump();
  for (int i = 0; i < viewers; ++i) {
    auto v = std::make_unique<Viewer>();
    char err[256] = {0};
    v->conn = mg_connect_websocket_client("127.0.0.1", port, 0, err, sizeof err, "/ws", nullptr,
                                          &on_data, &on_close, v.get());
    if (!v->conn) {
      std::fprintf(stderr, "viewer %d: cannot connect: %s\n", i, err);
      return 1;
    }
    mg_websocket_client_write(v->conn, MG_WEBSOCKET_OPCODE_TEXT, subscribe.data(),
                              subscribe.size());
    vs.push_back(std::move(v));
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(warmup));

  // The window: counters zeroed, CPU and frames read at both ends.
  for (auto& v : vs) {
    std::lock_guard lock(v->mu);
    v->pictures = v->texts = v->bytes = v->unreadable = 0;
    v->latency_ms.clear();
    v->frames.clear();
  }
  pids.push_back(int(::getpid())); // this load itself, last: it shares the machine
  std::vector<double> cpu0;
  for (const int pid : pids)
    cpu0.push_back(cpu_seconds(pid));
  std::vector<std::optional<uint64_t>> each0;
  for (const auto& s : streams)
    each0.push_back(processed(port, metrics_port, s));
  const auto p0 = each0.front();
  // The gateway's own counters: frames it took from DDS, texts it dropped
  // for viewers that were behind (where a missing frame was lost).
  const auto gateway = [&] {
    const json g = json::parse(http_get(port, "/api/gateway"), nullptr, false);
    return g.is_object() ? g : json::object();
  };
  const json g0 = gateway();
  const auto t0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  std::vector<std::optional<uint64_t>> each1;
  for (const auto& s : streams)
    each1.push_back(processed(port, metrics_port, s));
  const auto p1 = each1.front();
  const json g1 = gateway();
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  json out;
  out["viewers"] = viewers;
  out["all_tracks"] = all_tracks;
  for (const char* k : {"frames", "texts_sent", "texts_dropped"})
    if (g0.contains(k) && g1.contains(k) && g0[k].is_number() && g1[k].is_number())
      out[std::string("gateway_") + k + "_per_s"] =
          (g1[k].get<double>() - g0[k].get<double>()) / std::max(1e-9, seconds);
  out["seconds"] = elapsed;
  out["pipeline_fps"] = p0 && p1 ? double(*p1 - *p0) / elapsed : 0.0;
  json cpu = json::array();
  for (size_t i = 0; i < pids.size(); ++i)
    cpu.push_back(
        {{"pid", pids[i]}, {"cpu_percent", 100 * (cpu_seconds(pids[i]) - cpu0[i]) / elapsed}});
  out["cpu"] = cpu;
  std::vector<double> all_latency, per_viewer_fps, per_viewer_texts;
  uint64_t bytes = 0, closed = 0, unreadable = 0;
  for (auto& v : vs) {
    std::lock_guard lock(v->mu);
    per_viewer_fps.push_back(double(v->pictures) / elapsed);
    per_viewer_texts.push_back(double(v->texts) / elapsed);
    all_latency.insert(all_latency.end(), v->latency_ms.begin(), v->latency_ms.end());
    bytes += v->bytes;
    closed += v->closed ? 1 : 0;
    unreadable += v->unreadable;
  }
  out["pictures_per_viewer_fps_min"] =
      per_viewer_fps.empty() ? 0 : *std::min_element(per_viewer_fps.begin(), per_viewer_fps.end());
  out["pictures_per_viewer_fps_median"] = quantile(per_viewer_fps, 0.5);
  out["texts_per_viewer_per_s_median"] = quantile(per_viewer_texts, 0.5);
  out["receive_latency_ms_p50"] = quantile(all_latency, 0.5);
  out["receive_latency_ms_p99"] = quantile(all_latency, 0.99);
  out["megabytes_per_s"] = double(bytes) / elapsed / 1e6;
  out["viewers_closed"] = closed;
  out["texts_unreadable"] = unreadable;
  // Per stream: the pipeline's rate and what each viewer got of it (a
  // viewer keeps the rate when it gets every frame the server published).
  json per_stream = json::array();
  for (size_t k = 0; k < streams.size(); ++k) {
    const double published = each0[k] && each1[k] ? double(*each1[k] - *each0[k]) / elapsed : 0.0;
    std::vector<double> got;
    for (auto& v : vs) {
      std::lock_guard lock(v->mu);
      const auto it = v->frames.find(streams[k]);
      got.push_back(it == v->frames.end() ? 0.0 : double(it->second) / elapsed);
    }
    const double least = got.empty() ? 0 : *std::min_element(got.begin(), got.end());
    per_stream.push_back({{"stream", streams[k]},
                          {"pipeline_fps", published},
                          {"frames_per_viewer_fps_min", least},
                          {"frames_per_viewer_fps_median", quantile(got, 0.5)},
                          {"least_viewer_share", published > 0 ? least / published : 0.0}});
  }
  out["streams"] = per_stream;
  std::printf("%s\n", out.dump().c_str());
  for (auto& v : vs)
    mg_close_connection(v->conn);
  return 0;
}
