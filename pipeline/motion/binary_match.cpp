#include "pipeline/motion/binary_match.h"

#include <climits>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace motiontrack {

namespace {

struct Nearest {
  int d1 = INT_MAX, d2 = INT_MAX, j1 = -1;
};

// The nearest two of `rows` train rows to one query row.
inline __attribute__((always_inline)) Nearest
nearest_two_body(const uint64_t* query, const uint64_t* train, int rows, int words) {
  Nearest n;
  for (int j = 0; j < rows; ++j, train += words) {
    int d = 0;
    for (int w = 0; w < words; ++w)
      d += __builtin_popcountll(query[w] ^ train[w]);
    // Strictly nearer replaces, so the first of equal distances stays first.
    if (d < n.d1)
      n.d2 = n.d1, n.d1 = d, n.j1 = j;
    else if (d < n.d2)
      n.d2 = d;
  }
  return n;
}

// Built twice, with the CPU's popcount instruction and without, and chosen
// once at run time. Not by GCC's target_clones: its resolver runs while the
// loader relocates, before a sanitizer's runtime is up, and crashed every
// ThreadSanitizer build's start.
__attribute__((target("popcnt"))) Nearest nearest_two_popcnt(const uint64_t* q, const uint64_t* t,
                                                             int rows, int words) {
  return nearest_two_body(q, t, rows, words);
}
Nearest nearest_two_portable(const uint64_t* q, const uint64_t* t, int rows, int words) {
  return nearest_two_body(q, t, rows, words);
}
using NearestTwo = Nearest (*)(const uint64_t*, const uint64_t*, int, int);
NearestTwo pick_nearest_two() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("popcnt") ? nearest_two_popcnt : nearest_two_portable;
}

// The rows as 64-bit words, contiguous (a cv::Mat row need not be aligned).
std::vector<uint64_t> words_of(const cv::Mat& m, int words) {
  std::vector<uint64_t> out(size_t(m.rows) * words);
  for (int r = 0; r < m.rows; ++r)
    std::memcpy(&out[size_t(r) * words], m.ptr(r), size_t(words) * 8);
  return out;
}

} // namespace

std::vector<std::pair<int, int>> ratio_matches(const cv::Mat& query, const cv::Mat& train,
                                               double ratio) {
  std::vector<std::pair<int, int>> out;
  if (query.empty() || train.rows < 2)
    return out;
  if (query.type() != CV_8U || train.type() != CV_8U || query.cols != train.cols ||
      query.cols % 8 != 0)
    throw std::invalid_argument("ratio_matches: CV_8U rows of the same multiple of 8 bytes");
  const int words = query.cols / 8;
  static const NearestTwo nearest_two = pick_nearest_two();
  const std::vector<uint64_t> q = words_of(query, words), t = words_of(train, words);
  for (int i = 0; i < query.rows; ++i) {
    const Nearest n = nearest_two(&q[size_t(i) * words], t.data(), train.rows, words);
    if (n.d1 < ratio * n.d2)
      out.emplace_back(i, n.j1);
  }
  return out;
}

} // namespace motiontrack
