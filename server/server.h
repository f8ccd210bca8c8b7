// The server's parts, owned by one object in the order they depend on each
// other: the DDS participant before everything written through it, the
// publishers before the pipeline whose sinks hold them, the pipeline
// before the command server and the metrics endpoint that call into it.
// Members are destroyed in the reverse order, so every path out (a signal,
// the end of the streams, an exception half-way through the start) takes
// the parts down right: nothing is used after it is gone, and the final
// stream states are published before the participant goes.
#pragma once

#include <memory>
#include <set>
#include <string>

#include "net/command_server.h"
#include "net/participant.h"
#include "net/publisher.h"
#include "pipeline/live/live_pipeline.h"
#include "server/config.h"
#include "server/dds_bridge.h"
#include "server/metrics_server.h"
#include "server/preview_sink.h"
#include "server/runtime_streams.h"
#include "server/standby.h"

namespace motiontrack {

class Server {
public:
  // Builds every part the config asks for (loads the models, creates the
  // DDS entities, binds /metrics); starts no stream. The streams are the
  // config's with the state file's changes applied (cameras added and
  // removed at runtime). Throws naming what failed; what was built before
  // is taken down in order.
  explicit Server(const ServerConfig& config);
  // stop(), and then the members in reverse order.
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Waits up to dds.wait_for_readers_s for a FrameTracks reader, then
  // starts the streams.
  void start();
  // Stops in the order a clean exit needs: no more commands, the sources
  // stopped and every frame read drained to the sinks, the previews, then
  // the final stream states published. Idempotent.
  void stop();

  // The periodic work of the main loop: each stream's status on DDS (a DDS
  // error is logged and the next round retries), and the log line.
  void publish_statuses();
  void log_status_lines();
  // The final lines after stop(): every stream and its tracks.
  void log_final();

  bool done() const { return pipeline_->done(); }
  LivePipeline& pipeline() { return *pipeline_; }
  // The bound /metrics port (0 when metrics are off).
  int metrics_port() const;
  // server.name, or the host name when it is not set.
  const std::string& name() const { return name_; }

private:
  std::string metrics_text() const;

  const ServerConfig config_;
  const std::string name_;
  std::unique_ptr<RuntimeStreams> runtime_streams_;
  // In dependency order; see the file comment.
  std::unique_ptr<net::Participant> dds_;
  std::shared_ptr<net::Publisher> publisher_;
  // The streams this server is the standby of, and their writers (a lower
  // ownership strength: readers prefer the primary's while it is alive).
  std::set<std::string> standby_ids_;
  std::shared_ptr<net::Publisher> standby_publisher_;
  std::shared_ptr<PreviewSink> previews_;
  std::unique_ptr<LivePipeline> pipeline_;
  std::unique_ptr<Standby> standby_;
  std::unique_ptr<CommandTarget> command_target_;
  std::unique_ptr<net::CommandServer> commands_;
  std::unique_ptr<MetricsServer> metrics_;
  bool started_ = false, stopped_ = false;
};

} // namespace motiontrack
