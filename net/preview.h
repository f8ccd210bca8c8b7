// Preview pictures: a downscaled JPEG of a stream's frames, for viewers.
// Each stream has its own topic (preview_topic_name()), so the server asks
// DDS "is anyone reading this stream?" per stream, and encodes only then.
// QoS: best-effort keep-last 1 — a viewer wants the newest picture, and a
// lost one is replaced by the next within a tenth of a second.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "net/net_types.h"
#include "net/participant.h"

namespace motiontrack::net {

// "motiontrack/Preview/" + the stream id with every byte outside
// [A-Za-z0-9] written as _XX (hex): DDS topic names allow few characters,
// and the escape is reversible, so two ids never share a topic.
std::string preview_topic_name(const std::string& stream_id);

// The server side: one writer per stream, created on first use.
// Thread-safe.
class PreviewPublisher {
public:
  explicit PreviewPublisher(Participant& participant);
  ~PreviewPublisher();
  PreviewPublisher(const PreviewPublisher&) = delete;
  PreviewPublisher& operator=(const PreviewPublisher&) = delete;

  // Readers matched to the stream's preview topic now (0: nobody watches).
  int readers(const std::string& stream_id);
  void publish(const PreviewData& preview);

private:
  int32_t writer(const std::string& stream_id); // (with mu_ held)
  Participant& participant_;
  std::mutex mu_;
  std::map<std::string, int32_t> writers_;
};

// The viewer side: a reader of one stream's previews, with each picture
// pushed to the callback on Cyclone DDS's receive thread. Deleting it
// unmatches the server's writer, which then stops encoding that stream
// (once no other reader is left).
class PreviewSubscription {
public:
  using Callback = std::function<void(PreviewData&&)>;
  PreviewSubscription(Participant& participant, const std::string& stream_id, Callback callback);
  ~PreviewSubscription();
  PreviewSubscription(const PreviewSubscription&) = delete;
  PreviewSubscription& operator=(const PreviewSubscription&) = delete;
  void deliver(PreviewData&& p) { callback_(std::move(p)); } // (called by the listener)

private:
  int32_t topic_ = 0, reader_ = 0;
  Callback callback_;
};

} // namespace motiontrack::net
