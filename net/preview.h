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
// Previews are owned exclusively, as tracks and status are: a standby's
// pictures of a stream reach viewers only while its primary's do not.
// Thread-safe.
class PreviewPublisher {
public:
  // The ownership strength of a stream's writer (a standby's are weaker);
  // unset: QosParams' default for every stream.
  using StrengthOf = std::function<int32_t(const std::string& stream_id)>;
  explicit PreviewPublisher(Participant& participant, StrengthOf strength_of = {});
  ~PreviewPublisher();
  PreviewPublisher(const PreviewPublisher&) = delete;
  PreviewPublisher& operator=(const PreviewPublisher&) = delete;

  // Readers matched to the stream's preview topic now (0: nobody watches).
  int readers(const std::string& stream_id);
  void publish(const PreviewData& preview);
  // A stream removed: its writer (and topic handle) deleted; a later
  // publish or readers() of the id makes a new one.
  void forget(const std::string& stream_id);
  size_t writers() const; // streams with a writer now

  struct Entities;

private:
  int32_t writer(const std::string& stream_id); // (with mu_ held)
  Participant& participant_;
  StrengthOf strength_of_;
  mutable std::mutex mu_;
  std::unique_ptr<Entities> e_;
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

  struct Entities;

private:
  Callback callback_;
  std::unique_ptr<Entities> e_; // after the callback the listener calls
};

} // namespace motiontrack::net
