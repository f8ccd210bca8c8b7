#include "server/server.h"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include <spdlog/spdlog.h>

#include "net/heap_use.h"
#include "net/limits.h"
#include "server/dds_bridge.h"
#include "server/log_sink.h"
#include "server/metrics_text.h"

namespace motiontrack {

namespace {

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0 || !name[0])
    return "motiontrack";
  const std::string n = name;
  return net::text_problem(n, net::kMaxServerNameLength).empty() ? n : "motiontrack";
}

std::string folder_of(const std::string& file) {
  const std::string dir = std::filesystem::path(file).parent_path().string();
  return dir.empty() ? "." : dir;
}

// A standby's writers: below any primary's (the default strength is 100).
constexpr int32_t kStandbyStrength = 1;

} // namespace

Server::Server(const ServerConfig& config)
    : config_(config), name_(config.name.empty() ? host_name() : config.name),
      runtime_streams_(
          std::make_unique<RuntimeStreams>(config.state_file, folder_of(config.file))) {
  const ServerConfig& cfg = config_;
  std::vector<StreamParams> streams, standby;
  for (auto& s : runtime_streams_->apply(cfg.streams))
    (s.standby ? standby : streams).push_back(std::move(s));
  for (const auto& s : standby)
    standby_ids_.insert(s.id);
  if (!standby.empty() && !cfg.dds.enabled)
    throw ConfigError(cfg.file +
                      ": a standby stream needs DDS (dds.enabled) to follow its primary");
  if (cfg.dds.enabled) {
    dds_ = std::make_unique<net::Participant>(cfg.dds.config, uint32_t(cfg.dds.domain),
                                              cfg.dds.security);
    publisher_ = std::make_shared<net::Publisher>(*dds_, cfg.dds.qos);
    if (!standby.empty()) {
      net::QosParams weaker = cfg.dds.qos;
      weaker.ownership_strength = kStandbyStrength;
      standby_publisher_ = std::make_shared<net::Publisher>(*dds_, weaker);
    }
    if (cfg.dds.preview.enabled) {
      // A standby's pictures are weaker, as its tracks are (the set is
      // fixed before the first writer is made).
      const int32_t strength = cfg.dds.qos.ownership_strength;
      auto strength_of = [this, strength](const std::string& id) {
        return standby_ids_.count(id) > 0 ? kStandbyStrength : strength;
      };
      previews_ = std::make_shared<PreviewSink>(
          std::make_shared<net::PreviewPublisher>(*dds_, strength_of), cfg.dds.preview);
    }
  }
  pipeline_ = std::make_unique<LivePipeline>(cfg.pipeline, cfg.tracker, cfg.detector, streams);
  pipeline_->add_sink(std::make_shared<LogSink>());
  pipeline_->set_fault_reporter([](const std::string& where, const std::string& what, uint64_t n) {
    spdlog::warn("fault in {} (contained, the frame went on): {}{}", where,
                 net::printable(what, 200),
                 n > 1 ? " (" + std::to_string(n) + " since the last report)" : std::string());
  });
  if (publisher_)
    pipeline_->add_sink(std::make_shared<DdsTrackSink>(
        publisher_, [this](const std::string& id) { return !standby_ids_.count(id); }));
  if (standby_publisher_)
    pipeline_->add_sink(std::make_shared<DdsTrackSink>(
        standby_publisher_, [this](const std::string& id) { return standby_ids_.count(id) > 0; }));
  if (previews_)
    pipeline_->add_sink(previews_);
  if (!standby.empty()) {
    standby_ = std::make_unique<Standby>(*dds_, cfg.dds.qos, *pipeline_, standby,
                                         cfg.dds.qos.liveliness_s);
    spdlog::info("standby for {} streams (opened only when their primary is lost)", standby.size());
  }
  if (dds_) {
    command_target_ = std::make_unique<CommandTarget>(
        CommandTarget{*pipeline_, name_, runtime_streams_.get(), folder_of(cfg.file)});
    commands_ = std::make_unique<net::CommandServer>(*dds_, [this](const net::CommandData& c) {
      // One thread takes every command: a handler that took long (an
      // add-stream opening a slow source) delays the rest, so it is logged.
      const auto t0 = std::chrono::steady_clock::now();
      net::Answer a = handle_command(*command_target_, c);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (s > 0.5)
        spdlog::warn("dds: command {} for stream '{}' took {:.1f} s to hand over", int(c.kind),
                     net::printable(c.stream_id), s);
      return a;
    });
    spdlog::info("dds: server '{}' publishing on domain {} with {}", net::printable(name_),
                 cfg.dds.domain, dds_->config());
    if (runtime_streams_->changes())
      spdlog::info("streams: the config's, with the changes made at runtime in {}",
                   net::printable(runtime_streams_->path(), 300));
  }
  if (cfg.metrics.enabled) {
    metrics_ = std::make_unique<MetricsServer>(cfg.metrics.address, cfg.metrics.port,
                                               [this] { return metrics_text(); });
    spdlog::info("metrics: http://{}:{}/metrics", cfg.metrics.address, metrics_->port());
  }
}

Server::~Server() {
  try {
    stop();
  } catch (const std::exception& e) {
    spdlog::error("stopping the server: {}", e.what());
  }
}

int Server::metrics_port() const {
  return metrics_ ? metrics_->port() : 0;
}

std::string Server::metrics_text() const {
  std::string text = prometheus_text(pipeline_->metrics(), pipeline_->workers());
  if (previews_) {
    const auto c = previews_->counters();
    text += preview_prometheus_text(c.published, c.replaced, c.encode_ms_mean);
  }
  const auto heap = net::heap_use();
  return text + faults_prometheus_text(pipeline_->faults()) +
         heap_prometheus_text(heap.in_use, heap.free_kept);
}

void Server::start() {
  if (started_)
    return;
  started_ = true;
  if (publisher_ && config_.dds.wait_for_readers_s > 0) {
    const auto until = std::chrono::steady_clock::now() +
                       std::chrono::duration<double>(config_.dds.wait_for_readers_s);
    while (publisher_->frame_readers() == 0 && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    spdlog::info("dds: {} FrameTracks readers matched", publisher_->frame_readers());
  }
  spdlog::info("starting {} streams, {} detection workers", pipeline_->stream_ids().size(),
               pipeline_->workers());
  pipeline_->start();
}

void Server::stop() {
  if (stopped_)
    return;
  stopped_ = true;
  commands_.reset(); // no command may reach a stopping pipeline
  standby_.reset();  // nor a takeover
  pipeline_->stop();
  if (previews_)
    previews_->stop();
  if (started_)
    publish_statuses(); // the final states
}

void Server::publish_statuses() {
  if (!publisher_)
    return;
  try {
    // Under the publisher's status lock: a stream removed meanwhile is not
    // written back after its dispose.
    const auto statuses = [this](bool of_standby) {
      return [this, of_standby] {
        std::vector<net::StatusData> out;
        for (const auto& st : pipeline_->status())
          if ((standby_ids_.count(st.id) > 0) == of_standby)
            out.push_back(to_net(st));
        return out;
      };
    };
    publisher_->publish_statuses(statuses(false));
    if (standby_publisher_)
      standby_publisher_->publish_statuses(statuses(true));
  } catch (const std::exception& e) {
    spdlog::warn("dds: status not published: {}", e.what());
  }
}

void Server::log_status_lines() {
  for (const auto& m : pipeline_->metrics())
    spdlog::info("{}", status_line(m));
}

void Server::log_final() {
  for (const auto& m : pipeline_->metrics()) {
    spdlog::info("final: {}", status_line(m));
    std::vector<TrackRecord> tracks;
    pipeline_->list_targets(m.status.id, tracks);
    for (const auto& t : tracks)
      spdlog::info("final: stream {} track {}{}: {} at {:.0f},{:.0f} {:.0f}x{:.0f}", m.status.id,
                   t.id, t.label.empty() ? "" : " (" + net::printable(t.label) + ")",
                   to_string(t.result.state), t.result.box.x, t.result.box.y, t.result.box.w,
                   t.result.box.h);
  }
}

} // namespace motiontrack
