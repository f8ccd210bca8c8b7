// motiontrack-dds-bench: FrameTracks publish-to-receive latency on loopback
// DDS with 1, 16 and 128 tracks per sample, next to ddsperf's ping-pong
// latency measured in the same run, and the samples per second sustained
// with 128 tracks. Not a test.
//
// The publisher and the subscriber are two processes (as ddsperf's ping
// and pong are), on the loopback-only configuration. Both read the same
// steady clock (CLOCK_MONOTONIC), so one-way latency is the receive time
// minus the publish_ns carried in the sample.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "net/client.h"
#include "net/participant.h"
#include "net/publisher.h"

namespace net = motiontrack::net;
using json = nlohmann::json;

namespace {

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

double quantile(std::vector<double> v, double q) {
  if (v.empty())
    return 0;
  std::sort(v.begin(), v.end());
  return v[size_t(q * double(v.size() - 1))];
}

net::FrameData frame(const std::string& stream, int tracks, int64_t seq) {
  net::FrameData f;
  f.stream_id = stream;
  f.frame_seq = seq;
  f.width = 640;
  f.height = 480;
  for (int i = 0; i < tracks; ++i) {
    net::TrackData t;
    t.stream_id = stream;
    t.track_id = i + 1;
    t.frame_seq = seq;
    t.box = {float(i), 10, 40, 80};
    t.confidence = 0.9f;
    t.label = "person";
    f.tracks.push_back(std::move(t));
  }
  return f;
}

// The subscriber process: records (tracks, latency) until told the run is over.
int subscriber(const std::string& out_file, double seconds, const std::string& security) {
  net::Participant p({}, 0, {security, "viewer"});
  net::QosParams qos;
  qos.reliable_tracks = true;
  qos.track_history = 16;
  std::map<size_t, std::vector<double>> lat;
  std::map<std::string, uint64_t> count;
  std::map<std::string, std::pair<int64_t, int64_t>> span;
  std::mutex mu;
  // Received on DDS's own receive thread (the listener), as ddsperf's pong does.
  net::FrameListener listener(p, qos, [&](const net::FrameData& f) {
    const int64_t t = now_ns();
    std::lock_guard lock(mu);
    const std::string phase = f.frame_seq >= 1'000'000 ? "throughput" : "latency";
    if (phase == "latency")
      lat[f.tracks.size()].push_back(double(t - f.publish_ns) * 1e-3);
    ++count[phase];
    auto& s = span[phase];
    if (s.first == 0)
      s.first = t;
    s.second = t;
  });
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  std::lock_guard lock(mu);
  json j;
  for (const auto& [n, v] : lat)
    j["latency_us"][std::to_string(n)] = {
        {"p50", quantile(v, 0.5)}, {"p99", quantile(v, 0.99)}, {"samples", v.size()}};
  j["throughput_received"] = count["throughput"];
  j["throughput_span_s"] = double(span["throughput"].second - span["throughput"].first) * 1e-9;
  std::ofstream(out_file) << j.dump(2);
  return 0;
}

// ddsperf ping-pong on the same configuration: the median round trip.
double ddsperf_round_trip_us(double seconds) {
  const pid_t pong = ::fork();
  if (pong == 0) {
    ::freopen("/dev/null", "w", stdout);
    ::execlp("ddsperf", "ddsperf", "-D", std::to_string(int(seconds) + 3).c_str(), "pong", nullptr);
    std::_Exit(127);
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const std::string cmd = "ddsperf -D " + std::to_string(int(seconds)) + " ping 2>&1";
  FILE* f = ::popen(cmd.c_str(), "r");
  std::vector<double> medians;
  char line[1024];
  // Lines like: "[1234] 1.000  rtt min 51.2us mean 60.4us 50% 58.9us 90% ..."
  const std::regex re(R"(50%\s+([0-9.]+)us)");
  while (f && std::fgets(line, sizeof line, f)) {
    std::cmatch m;
    if (std::regex_search(line, m, re))
      medians.push_back(std::stod(m[1]));
  }
  if (f)
    ::pclose(f);
  ::kill(pong, SIGTERM);
  ::waitpid(pong, nullptr, 0);
  return quantile(medians, 0.5);
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"MotionTrack DDS latency benchmark"};
  std::string sub_out, out_json, security, netns;
  double seconds = 4;
  int rate = 100;
  app.add_option("--subscriber", sub_out, "(internal) run as the subscriber, write here");
  app.add_option("--seconds", seconds, "seconds per track count");
  app.add_option("--rate", rate, "FrameTracks samples per second in the latency phase");
  app.add_option("--json", out_json, "write the results here");
  app.add_option("--security", security,
                 "DDS Security: a folder of scripts/make-dds-security.sh (publisher: server, "
                 "subscriber: viewer); ddsperf stays without");
  app.add_option("--subscriber-netns", netns,
                 "run the subscriber in this network namespace (a host of scripts/netlab.sh), "
                 "so that the samples cross a link");
  CLI11_PARSE(app, argc, argv);
  const std::vector<int> sizes = {1, 16, 128};
  const double total = seconds * double(sizes.size()) + seconds + 6;
  if (!sub_out.empty())
    return subscriber(sub_out, total, security);

  try {
    // The same loopback-only configuration for ddsperf and both processes.
    if (!std::getenv("CYCLONEDDS_URI"))
      ::setenv("CYCLONEDDS_URI", ("file://" + net::default_dds_config()).c_str(), 1);
    const double rtt = ddsperf_round_trip_us(seconds);
    std::printf("ddsperf ping-pong: median round trip %.1f us, one way %.1f us\n", rtt, rtt / 2);

    const std::string tmp = "/tmp/motiontrack-dds-bench-" + std::to_string(::getpid()) + ".json";
    const pid_t child = ::fork();
    if (child == 0) {
      std::vector<std::string> args;
      if (!netns.empty())
        args = {"/usr/sbin/ip", "netns", "exec", netns};
      char self[4096] = {0};
      if (::readlink("/proc/self/exe", self, sizeof self - 1) <= 0)
        std::_Exit(127);
      args.insert(args.end(), {self, "--subscriber", tmp});
      if (!security.empty())
        args.insert(args.end(), {"--security", security});
      std::vector<char*> cargs;
      for (auto& a : args)
        cargs.push_back(a.data());
      cargs.push_back(nullptr);
      ::execv(cargs[0], cargs.data());
      std::_Exit(127);
    }
    net::Participant p({}, 0, {security, "server"});
    net::QosParams qos;
    qos.reliable_tracks = true;
    qos.track_history = 16;
    net::Publisher pub(p, qos);
    for (int i = 0; i < 500 && pub.frame_readers() < 1; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (pub.frame_readers() < 1)
      throw std::runtime_error("the subscriber process was not matched");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    int64_t seq = 0;
    for (int n : sizes) {
      const auto period = std::chrono::nanoseconds(1'000'000'000 / rate);
      auto next = std::chrono::steady_clock::now();
      const auto until = next + std::chrono::duration<double>(seconds);
      while (std::chrono::steady_clock::now() < until) {
        net::FrameData f = frame("bench", n, seq++);
        f.publish_ns = now_ns();
        pub.publish_frame(f);
        next += period;
        std::this_thread::sleep_until(next);
      }
    }
    // Throughput: 128 tracks per sample, as fast as the writer goes.
    uint64_t sent = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const auto until = t0 + std::chrono::duration<double>(seconds);
    net::FrameData f = frame("bench", 128, 1'000'000);
    while (std::chrono::steady_clock::now() < until) {
      f.frame_seq = 1'000'000 + int64_t(sent++);
      f.publish_ns = now_ns();
      pub.publish_frame(f);
    }
    const double sent_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    int status = 0;
    ::waitpid(child, &status, 0);
    std::ifstream in(tmp);
    json r = json::parse(in);
    std::remove(tmp.c_str());
    r["security"] = !security.empty();
    r["subscriber_netns"] = netns;
    r["ddsperf_rtt_us"] = rtt;
    r["ddsperf_one_way_us"] = rtt / 2;
    r["throughput_sent"] = sent;
    r["throughput_sent_per_s"] = double(sent) / sent_s;
    r["throughput_received_per_s"] =
        r["throughput_span_s"].get<double>() > 0
            ? r["throughput_received"].get<double>() / r["throughput_span_s"].get<double>()
            : 0.0;
    for (int n : sizes) {
      const auto& l = r["latency_us"][std::to_string(n)];
      std::printf("FrameTracks with %3d tracks: p50 %.1f us, p99 %.1f us (%d samples) = %.2f x "
                  "ddsperf one-way\n",
                  n, l["p50"].get<double>(), l["p99"].get<double>(), l["samples"].get<int>(),
                  l["p50"].get<double>() / (rtt / 2));
    }
    const double ratio16 = r["latency_us"]["16"]["p50"].get<double>() / (rtt / 2);
    r["met_p50_16_le_3x_ddsperf_one_way"] = ratio16 <= 3;
    std::printf("128 tracks: %.0f samples/s sent, %.0f received; 16-track p50 = %.2f x one-way "
                "(<= 3: %s)\n",
                r["throughput_sent_per_s"].get<double>(),
                r["throughput_received_per_s"].get<double>(), ratio16,
                ratio16 <= 3 ? "met" : "NOT met");
    if (!out_json.empty())
      std::ofstream(out_json) << r.dump(2) << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
