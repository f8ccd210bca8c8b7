#include "pipeline/live/target_places.h"

namespace motiontrack::live {

std::optional<TargetPlaces> TargetPlaces::claim(std::atomic<int>& stream, int stream_limit,
                                                std::atomic<int>& total, int total_limit, int n,
                                                Full& full) {
  if (stream.fetch_add(n) + n > stream_limit) {
    stream.fetch_sub(n);
    full = Full::Stream;
    return std::nullopt;
  }
  if (total.fetch_add(n) + n > total_limit) {
    give_back_places(stream, total, n);
    full = Full::Server;
    return std::nullopt;
  }
  return TargetPlaces(stream, total, n);
}

TargetPlaces::TargetPlaces(TargetPlaces&& other) noexcept
    : stream_(other.stream_), total_(other.total_), n_(other.n_) {
  other.n_ = 0;
}

TargetPlaces::~TargetPlaces() {
  if (n_ > 0)
    give_back_places(stream_, total_, n_);
}

} // namespace motiontrack::live
