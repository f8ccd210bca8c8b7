// motiontrack-server: the live tracking server. Reads a YAML config,
// starts the stage pipeline over its streams, serves /metrics, logs a
// status line per stream every few seconds, and on SIGINT/SIGTERM stops
// the sources, drains what was read, publishes the final states and exits 0.
#include <csignal>
#include <cstdlib>
#include <ctime>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "net/heap_use.h"
#include "server/config.h"
#include "server/runtime_streams.h"
#include "server/server.h"

namespace mt = motiontrack;

namespace {

int run(const std::string& config_path, const std::string& models, double duration_s,
        bool check_only) {
  mt::ServerConfig cfg = mt::load_config(config_path);
  if (!models.empty())
    cfg.detector.model_dir = models;
  const std::string detector_line = mt::resolve_detector(cfg);
  if (check_only) {
    // The state file too: what a start would run.
    const mt::RuntimeStreams state(cfg.state_file,
                                   std::filesystem::path(config_path).parent_path().string());
    const size_t streams = state.apply(cfg.streams).size();
    spdlog::info("{}: valid ({} streams{}); {}", config_path, streams,
                 state.changes() ? ", with the runtime changes in " + state.path() : "",
                 detector_line);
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

  mt::Server server(cfg); // its parts go down in order on every path out of here
  server.start();
  const auto start = std::chrono::steady_clock::now();
  auto next_log = start + std::chrono::duration<double>(cfg.log_interval_s);
  auto next_status = start;
  auto next_trim = start + std::chrono::seconds(mt::net::kTrimIntervalS);
  for (;;) {
    const timespec tick{0, 100'000'000};
    const int sig = sigtimedwait(&signals, nullptr, &tick);
    if (sig == SIGINT || sig == SIGTERM) {
      spdlog::info("{}: stopping (draining frames already read)", strsignal(sig));
      break;
    }
    const auto now = std::chrono::steady_clock::now();
    if (cfg.exit_when_done && server.done()) {
      spdlog::info("every stream has ended");
      break;
    }
    if (duration_s > 0 && now - start >= std::chrono::duration<double>(duration_s)) {
      spdlog::info("--duration reached: stopping");
      break;
    }
    if (now >= next_status) {
      // Counters and fps change without a state change: republish them.
      server.publish_statuses();
      next_status = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(cfg.dds.status_interval_s));
    }
    if (cfg.log_interval_s > 0 && now >= next_log) {
      server.log_status_lines();
      next_log = now + std::chrono::duration<double>(cfg.log_interval_s);
    }
    if (now >= next_trim) {
      if (const size_t given = mt::net::trim_heap())
        spdlog::debug("heap: {:.1f} MB of freed memory given back", double(given) / 1e6);
      next_trim = now + std::chrono::seconds(mt::net::kTrimIntervalS);
    }
  }
  server.stop();
  server.log_final();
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
