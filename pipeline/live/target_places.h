// The target budget's places: a stream may track at most so many targets,
// and the server so many in all. A place is claimed when a target is asked
// for (before its add command is queued, so that a flood of adds cannot pass
// the limit) and given back when the target is refused, removed or lost.
#pragma once

#include <atomic>
#include <optional>

namespace motiontrack::live {

// n places claimed on a stream's count and the server's, given back when it
// goes out of scope unless keep() handed them on (to the queued command,
// whose target gives them back when it goes: give_back_places()).
class TargetPlaces {
public:
  enum class Full { Stream, Server };
  // The places, or nothing with `full` saying which limit is reached.
  static std::optional<TargetPlaces> claim(std::atomic<int>& stream, int stream_limit,
                                           std::atomic<int>& total, int total_limit, int n,
                                           Full& full);
  TargetPlaces(TargetPlaces&& other) noexcept;
  TargetPlaces& operator=(TargetPlaces&&) = delete;
  TargetPlaces(const TargetPlaces&) = delete;
  ~TargetPlaces();
  void keep() { n_ = 0; }

private:
  TargetPlaces(std::atomic<int>& stream, std::atomic<int>& total, int n)
      : stream_(stream), total_(total), n_(n) {}
  std::atomic<int>& stream_;
  std::atomic<int>& total_;
  int n_;
};

// n places a stream's targets held, back to the stream's count and the
// server's.
inline void give_back_places(std::atomic<int>& stream, std::atomic<int>& total, int n = 1) {
  stream.fetch_sub(n, std::memory_order_relaxed);
  total.fetch_sub(n, std::memory_order_relaxed);
}

} // namespace motiontrack::live
