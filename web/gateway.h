// The gateway's DDS side: a DDS client like any other (it can run on any
// machine of the domain). It keeps each stream's latest status, relays
// every FrameTracks sample and, for the streams some viewer watches, every
// Preview picture, to the viewers subscribed to that stream; and it sends
// commands (add, remove, list targets) for the HTTP API.
//
// Threads: DDS's receive threads call on_frame()/on_preview() (they encode
// each message once and post it to the viewers: never a wait on a socket;
// a picture goes out with its own frame's tracks, see viewer.h);
// a status thread polls statuses and pushes them every status_interval_s;
// commands, called from civetweb's request threads, are serialised on one
// CommandCaller (single-threaded), made on the first command. One
// FrameTracks reader in all: the listener.
#pragma once

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "net/client.h"
#include "net/preview.h"
#include "web/gateway_config.h"
#include "web/viewer.h"

namespace motiontrack::web {

class Gateway {
public:
  explicit Gateway(const GatewayConfig& config);
  ~Gateway();
  Gateway(const Gateway&) = delete;
  Gateway& operator=(const Gateway&) = delete;

  std::vector<net::StatusData> streams() const;
  // One command and its reply; std::nullopt when no server answered in
  // command_timeout_s.
  std::optional<net::ReplyData> command(net::CommandData c);

  // Viewers. subscribe() replaces the viewer's set of streams; a stream's
  // Preview reader exists while at least one viewer is subscribed to it.
  std::shared_ptr<Viewer> add_viewer(Viewer::Send send);
  void remove_viewer(const std::shared_ptr<Viewer>& v);
  void subscribe(const std::shared_ptr<Viewer>& v, std::set<std::string> streams,
                 bool all_tracks = false);
  int viewers() const;

  struct Counters {
    uint64_t frames = 0, pictures = 0; // received from DDS
    // Since start, over every viewer: pictures sent, and those a slow
    // viewer lost (replaced before it took them), track messages dropped.
    uint64_t pictures_sent = 0, pictures_replaced = 0, texts_sent = 0, texts_dropped = 0;
  };
  Counters counters() const;
  const std::string& dds_config() const { return participant_.config(); }

private:
  void on_frame(const net::FrameData& f);
  void on_preview(net::PreviewData&& p);
  void run_status();
  void retain_previews(const std::set<std::string>& add, const std::set<std::string>& drop);

  GatewayConfig cfg_;
  net::Participant participant_;

  mutable std::mutex status_mu_;
  std::vector<net::StatusData> status_;
  std::unique_ptr<net::StatusReader> status_reader_;

  std::mutex command_mu_;
  std::unique_ptr<net::CommandCaller> commands_; // made on the first command

  mutable std::mutex viewers_mu_;
  std::vector<std::shared_ptr<Viewer>> viewers_;
  Viewer::Counters departed_; // the counters of viewers gone (with viewers_mu_)
  std::mutex previews_mu_;    // previews_ (never held while a reader is created or deleted)
  struct PreviewRef {
    std::unique_ptr<net::PreviewSubscription> sub;
    int viewers = 0;
  };
  std::map<std::string, PreviewRef> previews_;

  // Each stream's recent tracks messages by frame, waiting for their
  // picture (which comes after its FrameTracks: it is encoded first).
  std::mutex recent_mu_;
  std::map<std::string, std::map<int64_t, Message>> recent_;

  std::atomic<uint64_t> frames_{0}, pictures_{0};
  std::mutex stop_mu_;
  std::condition_variable stop_cv_;
  bool stopping_ = false;
  std::thread status_thread_;
  std::unique_ptr<net::FrameListener> frames_listener_; // last: its callback uses the rest
};

} // namespace motiontrack::web
