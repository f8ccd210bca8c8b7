// A lock-free latency histogram: any thread records, any thread reads
// quantiles. Log-spaced buckets, 8 per octave from 1 µs (each about 9 %
// wide), so p50 and p99 come out within a bucket's width; the exact count,
// sum and maximum are kept beside.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>

namespace motiontrack {

class LatencyHistogram {
public:
  static constexpr int kPerOctave = 8;
  static constexpr int kBuckets = 28 * kPerOctave; // 1 µs … ~4.5 min

  void record_ns(int64_t ns) {
    // Counters only: relaxed is enough, readers want a recent view, not a
    // consistent snapshot across buckets.
    buckets_[bucket_of(ns)].fetch_add(1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
    sum_ns_.fetch_add(std::max<int64_t>(ns, 0), std::memory_order_relaxed);
    int64_t m = max_ns_.load(std::memory_order_relaxed);
    while (ns > m && !max_ns_.compare_exchange_weak(m, ns, std::memory_order_relaxed)) {
    }
  }

  uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  double sum_s() const { return double(sum_ns_.load(std::memory_order_relaxed)) * 1e-9; }
  double max_s() const { return double(max_ns_.load(std::memory_order_relaxed)) * 1e-9; }

  // The q-quantile (0..1) in seconds: the geometric middle of its bucket;
  // 0 when empty.
  double quantile_s(double q) const {
    std::array<uint64_t, kBuckets> c;
    uint64_t total = 0;
    for (int i = 0; i < kBuckets; ++i)
      total += c[i] = buckets_[i].load(std::memory_order_relaxed);
    if (total == 0)
      return 0;
    const double rank = q * double(total);
    uint64_t seen = 0;
    for (int i = 0; i < kBuckets; ++i) {
      seen += c[i];
      if (double(seen) >= rank && c[i] > 0)
        return std::min(lower_s(i) * std::pow(2.0, 0.5 / kPerOctave), max_s());
    }
    return max_s();
  }

private:
  static int bucket_of(int64_t ns) {
    if (ns <= 1000)
      return 0;
    const int b = int(std::floor(std::log2(double(ns) / 1000.0) * kPerOctave)) + 1;
    return std::min(b, kBuckets - 1);
  }
  static double lower_s(int b) {
    return b == 0 ? 0.0 : 1e-6 * std::pow(2.0, double(b - 1) / kPerOctave);
  }

  std::array<std::atomic<uint64_t>, kBuckets> buckets_{};
  std::atomic<uint64_t> count_{0};
  std::atomic<int64_t> sum_ns_{0}, max_ns_{0};
};

} // namespace motiontrack
