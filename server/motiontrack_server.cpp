// motiontrack-server: the live tracking server. Reads a YAML config,
// starts the stage pipeline over its streams, serves /metrics, logs a
// status line per stream every few seconds, and on SIGINT/SIGTERM stops
// the sources, drains what was read, publishes the final states and exits 0.
#include <csignal>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <spdlog/spdlog.h>

#include "net/command_server.h"
#include "net/limits.h"
#include "net/participant.h"
#include "net/publisher.h"
#include "pipeline/live/live_pipeline.h"
#include "server/config.h"
#include "server/dds_bridge.h"
#include "server/metrics_server.h"
#include "server/metrics_text.h"
#include "server/preview_sink.h"

namespace mt = motiontrack;
namespace net = motiontrack::net;

namespace {

// Logs what an operator wants to see in the log: tracks that start, go
// lost or are removed, and stream state changes.
class LogSink final : public mt::TrackSink {
public:
  std::string name() const override { return "log"; }
  void on_frame(const mt::FrameTracks& f) override {
    auto& known = seen_[f.stream_id];
    for (const auto& t : f.tracks)
      if (known.insert(t.id).second)
        spdlog::info("stream {}: track {}{} starts at {:.0f},{:.0f} {:.0f}x{:.0f} (frame {})",
                     f.stream_id, t.id, t.label.empty() ? "" : " (" + net::printable(t.label) + ")",
                     t.result.box.x, t.result.box.y, t.result.box.w, t.result.box.h, f.sequence);
    for (const int id : f.removed) {
      spdlog::info("stream {}: track {} ended (frame {})", f.stream_id, id, f.sequence);
      known.erase(id);
    }
  }
  void on_status(const mt::StreamStatus& s) override {
    std::lock_guard lock(mu_);
    if (s.last_error.empty() || s.state == mt::StreamState::Live)
      spdlog::info("stream {}: {}", s.id, mt::to_string(s.state));
    else
      spdlog::warn("stream {}: {} ({})", s.id, mt::to_string(s.state), s.last_error);
  }

private:
  std::map<std::string, std::set<int>> seen_; // publish thread only
  std::mutex mu_;                             // on_status comes from capture threads
};

int run(const std::string& config_path, const std::string& models, double duration_s,
        bool check_only) {
  mt::ServerConfig cfg = mt::load_config(config_path);
  if (!models.empty())
    cfg.detector.model_dir = models;
  const std::string detector_line = mt::resolve_detector(cfg);
  if (check_only) {
    spdlog::info("{}: valid ({} streams); {}", config_path, cfg.streams.size(), detector_line);
    return 0;
  }
  spdlog::info("{}", detector_line);
  cv::setNumThreads(cfg.opencv_threads);

  // SIGINT/SIGTERM are taken by sigtimedwait() below, on this thread only:
  // blocked before any thread starts, so every thread inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  mt::LivePipeline pipeline(cfg.pipeline, cfg.tracker, cfg.detector, cfg.streams);
  pipeline.add_sink(std::make_shared<LogSink>());
  pipeline.set_fault_reporter([](const std::string& where, const std::string& what, uint64_t n) {
    spdlog::warn("fault in {} (contained, the frame went on): {}{}", where,
                 net::printable(what, 200),
                 n > 1 ? " (" + std::to_string(n) + " since the last report)" : std::string());
  });
  // DDS: the participant outlives the pipeline's threads (declared before
  // them is not enough: stop() is called explicitly below, before these go).
  std::unique_ptr<mt::net::Participant> dds;
  std::shared_ptr<mt::net::Publisher> publisher;
  std::unique_ptr<mt::net::CommandServer> commands;
  std::shared_ptr<mt::PreviewSink> previews;
  if (cfg.dds.enabled) {
    dds = std::make_unique<mt::net::Participant>(cfg.dds.config, uint32_t(cfg.dds.domain));
    publisher = std::make_shared<mt::net::Publisher>(*dds, cfg.dds.qos);
    pipeline.add_sink(std::make_shared<mt::DdsTrackSink>(publisher));
    if (cfg.dds.preview.enabled) {
      previews = std::make_shared<mt::PreviewSink>(
          std::make_shared<mt::net::PreviewPublisher>(*dds), cfg.dds.preview);
      pipeline.add_sink(previews);
    }
    commands =
        std::make_unique<mt::net::CommandServer>(*dds, [&pipeline](const mt::net::CommandData& c) {
          return mt::handle_command(pipeline, c);
        });
    spdlog::info("dds: publishing on domain {} with {}", cfg.dds.domain, dds->config());
  }
  std::unique_ptr<mt::MetricsServer> metrics;
  if (cfg.metrics.enabled) {
    metrics = std::make_unique<mt::MetricsServer>(cfg.metrics.address, cfg.metrics.port, [&] {
      std::string text = mt::prometheus_text(pipeline.metrics(), pipeline.workers());
      if (previews) {
        const auto c = previews->counters();
        text += mt::preview_prometheus_text(c.published, c.replaced, c.encode_ms_mean);
      }
      text += mt::faults_prometheus_text(pipeline.faults());
      return text;
    });
    spdlog::info("metrics: http://{}:{}/metrics", cfg.metrics.address, metrics->port());
  }
  if (publisher && cfg.dds.wait_for_readers_s > 0) {
    const auto until = std::chrono::steady_clock::now() +
                       std::chrono::duration<double>(cfg.dds.wait_for_readers_s);
    while (publisher->frame_readers() == 0 && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    spdlog::info("dds: {} FrameTracks readers matched", publisher->frame_readers());
  }
  spdlog::info("starting {} streams, {} detection workers", cfg.streams.size(), pipeline.workers());
  pipeline.start();

  // A DDS error here is logged and the loop goes on (the next round retries).
  const auto publish_statuses = [&] {
    try {
      for (const auto& st : pipeline.status())
        publisher->publish_status(mt::to_net(st));
    } catch (const std::exception& e) {
      spdlog::warn("dds: status not published: {}", e.what());
    }
  };
  const auto start = std::chrono::steady_clock::now();
  auto next_log = start + std::chrono::duration<double>(cfg.log_interval_s);
  auto next_status = start;
  for (;;) {
    const timespec tick{0, 100'000'000};
    const int sig = sigtimedwait(&signals, nullptr, &tick);
    if (sig == SIGINT || sig == SIGTERM) {
      spdlog::info("{}: stopping (draining frames already read)", strsignal(sig));
      break;
    }
    const auto now = std::chrono::steady_clock::now();
    if (cfg.exit_when_done && pipeline.done()) {
      spdlog::info("every stream has ended");
      break;
    }
    if (duration_s > 0 && now - start >= std::chrono::duration<double>(duration_s)) {
      spdlog::info("--duration reached: stopping");
      break;
    }
    if (publisher && now >= next_status) {
      // Counters and fps change without a state change: republish them.
      publish_statuses();
      next_status = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(cfg.dds.status_interval_s));
    }
    if (cfg.log_interval_s > 0 && now >= next_log) {
      for (const auto& m : pipeline.metrics())
        spdlog::info("{}", mt::status_line(m));
      next_log = now + std::chrono::duration<double>(cfg.log_interval_s);
    }
  }
  commands.reset(); // no command may reach a stopping pipeline
  pipeline.stop();
  if (previews)
    previews->stop(); // before the participant goes
  if (publisher)
    publish_statuses(); // the final states
  for (const auto& m : pipeline.metrics()) {
    spdlog::info("final: {}", mt::status_line(m));
    std::vector<mt::TrackRecord> tracks;
    pipeline.list_targets(m.status.id, tracks);
    for (const auto& t : tracks)
      spdlog::info("final: stream {} track {}{}: {} at {:.0f},{:.0f} {:.0f}x{:.0f}", m.status.id,
                   t.id, t.label.empty() ? "" : " (" + net::printable(t.label) + ")",
                   mt::to_string(t.result.state), t.result.box.x, t.result.box.y, t.result.box.w,
                   t.result.box.h);
  }
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"MotionTrack live tracking server"};
  std::string config = "configs/default.yaml", models, level = "info";
  double duration = 0;
  bool check = false;
  app.add_option("-c,--config", config, "YAML config (see configs/default.yaml)");
  app.add_option("--models", models, "NanoTrack models folder (overrides detector.models)");
  app.add_option("--duration", duration,
                 "stop after this many seconds (0: run until done or signalled)");
  app.add_flag("--check", check, "validate the config and exit");
  app.add_option("--log-level", level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::from_str(level));
  try {
    return run(config, models, duration, check);
  } catch (const mt::ConfigError& e) {
    spdlog::error("config refused: {}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
