// motiontrack-web: the browser gateway. A DDS client of the MotionTrack
// servers on its domain, serving the overlay page, the JSON API and the
// WebSocket relay (see web/README.md).
#include <csignal>
#include <cstdio>
#include <ctime>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "net/heap_use.h"
#include "web/gateway.h"
#include "web/gateway_config.h"
#include "web/http_server.h"

namespace mw = motiontrack::web;

int main(int argc, char** argv) {
  CLI::App app{"MotionTrack web gateway: live streams, tracks and target control in a browser"};
  std::string config_path, address, token, static_root, dds_config, level = "info";
  int port = -1, domain = -1;
  double duration = 0;
  bool check = false;
  app.add_option("-c,--config", config_path, "YAML config (see configs/web.yaml)");
  app.add_option("--address", address, "listen address (overrides web.address)");
  app.add_option("--port", port, "listen port, 0 for any free one (overrides web.port)");
  app.add_option("--token", token, "control token (overrides web.token)");
  app.add_option("--static", static_root, "the page's folder (overrides web.static_root)");
  app.add_option("--dds-config", dds_config, "Cyclone DDS XML (overrides dds.config)");
  app.add_option("--domain", domain, "DDS domain (overrides dds.domain)");
  app.add_option("--duration", duration, "stop after this many seconds (0: until signalled)");
  app.add_flag("--check", check, "validate the config and exit");
  app.add_option("--log-level", level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::from_str(level));

  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr); // before any thread starts
  std::signal(SIGPIPE, SIG_IGN);                 // a browser gone mid-write is an error, not a kill

  mw::GatewayConfig cfg;
  try {
    if (!config_path.empty())
      cfg = mw::load_gateway_config(config_path);
    if (!address.empty())
      cfg.address = address;
    if (port >= 0)
      cfg.port = port;
    if (!token.empty())
      cfg.token = token;
    if (!static_root.empty())
      cfg.static_root = static_root;
    if (!dds_config.empty())
      cfg.dds_config = dds_config;
    if (domain >= 0)
      cfg.dds_domain = domain;
    mw::check_gateway_config(cfg);
  } catch (const mw::GatewayConfigError& e) {
    spdlog::error("config refused: {}", e.what());
    return 2;
  }
  if (check) {
    spdlog::info("{}: valid", config_path.empty() ? "built-in defaults" : config_path);
    return 0;
  }
  try {
    mw::Gateway gateway(cfg);
    mw::HttpServer http(cfg, gateway);
    spdlog::info("dds: domain {} with {}", cfg.dds_domain, gateway.dds_config());
    spdlog::info("web: serving {}{}", http.static_root(),
                 cfg.require_token ? "; control actions need the token" : "");
    // Tests and scripts read the port from this line.
    std::printf("web: listening on http://%s:%d/\n", cfg.address.c_str(), http.port());
    std::fflush(stdout);
    const auto start = std::time(nullptr);
    auto next_trim = std::time(nullptr) + motiontrack::net::kTrimIntervalS;
    for (;;) {
      const timespec tick{0, 200'000'000};
      const int sig = sigtimedwait(&signals, nullptr, &tick);
      if (sig == SIGINT || sig == SIGTERM) {
        spdlog::info("{}: stopping", strsignal(sig));
        break;
      }
      if (duration > 0 && std::difftime(std::time(nullptr), start) >= duration)
        break;
      if (std::time(nullptr) >= next_trim) {
        if (const size_t given = motiontrack::net::trim_heap())
          spdlog::debug("heap: {:.1f} MB of freed memory given back", double(given) / 1e6);
        next_trim = std::time(nullptr) + motiontrack::net::kTrimIntervalS;
      }
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
