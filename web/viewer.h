// One browser (WebSocket client) of the gateway: what it is subscribed to,
// and the messages waiting for it.
//
// The DDS side posts messages from DDS's receive threads and never waits
// for a viewer: each viewer has its own sender thread, which takes what is
// waiting and writes it to the socket. A slow viewer therefore loses
// pictures (one slot per stream: the newest wins) and, past viewer_queue,
// its oldest track messages — never another viewer's time.
//
// A picture travels with its own frame's tracks (tracks first, in one
// wake-up of the sender): ten of each a second at 10 fps previews. A
// viewer that asks for all_tracks also gets the tracks of the frames in
// between (25 a second from a 25 fps stream).
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

namespace motiontrack::web {

using Message = std::shared_ptr<const std::string>; // shared by every viewer it goes to

class Viewer {
public:
  // send(binary, bytes): false when the socket is gone.
  using Send = std::function<bool(bool binary, const std::string& bytes)>;
  Viewer(Send send, int queue_limit);
  ~Viewer(); // stops the sender thread
  Viewer(const Viewer&) = delete;
  Viewer& operator=(const Viewer&) = delete;

  void post_text(Message m); // tracks, replies: in order
  // A picture and its frame's tracks (may be null); the newest per stream wins.
  void post_picture(const std::string& stream, Message tracks, Message picture);
  void post_status(Message m); // the newest only
  void stop();

  void set_streams(std::set<std::string> streams, bool all_tracks = false);
  bool all_tracks() const { return all_tracks_.load(std::memory_order_relaxed); }
  bool wants(const std::string& stream) const;
  std::set<std::string> streams() const;

  struct Counters {
    uint64_t pictures_sent = 0, pictures_replaced = 0, texts_sent = 0, texts_dropped = 0;
  };
  Counters counters() const;

private:
  void run();

  Send send_;
  const size_t queue_limit_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Message> texts_;
  std::map<std::string, std::pair<Message, Message>> pictures_; // stream → (tracks, picture)
  std::atomic<bool> all_tracks_{false};
  Message status_;
  std::set<std::string> streams_;
  bool stopping_ = false;
  Counters counters_;
  std::thread thread_;
};

} // namespace motiontrack::web
