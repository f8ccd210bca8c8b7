// Image buffers used again once nobody else holds them: a stream's frames
// (its capture thread's pool) and the 8-bit crops (one pool per thread;
// NanoTrack's search crops go straight into its network's input instead).
//
// Why: these large blocks are allocated many times a second (a frame per
// frame, a 255 px crop per target-frame) and freed soon after, often by
// another thread. With glibc's allocator they share the threads' arenas with
// small long-lived blocks, and the server's resident size crept up in the
// soak run although the heap in use did not grow. Mapping every large block
// on its own instead (a fixed M_MMAP_THRESHOLD) slowed the creep but doubled
// the server's CPU in page faults (BENCHMARKS.md, "Chaos, soak and
// sanitizers"). Reusing the buffers costs neither.
//
// A pool is used by one thread; the buffers it hands out may be held and
// dropped by any thread, through ordinary cv::Mat references.
#pragma once

#include <cstddef>
#include <vector>

#include <opencv2/core.hpp>

namespace motiontrack {

class BufferPool {
public:
  explicit BufferPool(size_t capacity) : capacity_(capacity) {}

  // A Mat of `size` and `type` that nobody else holds: a pooled one when one
  // is free, otherwise a new one (kept in the pool while there is room).
  // Writing into it is safe until it is handed on. It is continuous, and its
  // block has kSlack bytes to spare after its last row (it is a view of the
  // first rows of a slightly taller block), so that a vector writer may run
  // past the end: FFmpeg's swscale converts a decoded frame straight into it
  // (pipeline/live/ffmpeg_video). Mind that a view's dataend is its block's.
  cv::Mat acquire(cv::Size size, int type);

  static constexpr size_t kSlack = 64;
  // A new Mat as acquire() makes them: kSlack bytes to spare after its end,
  // the first rows of a slightly taller block (still one continuous Mat).
  static cv::Mat with_slack(cv::Size size, int type);

  size_t pooled() const { return mats_.size(); }

private:
  size_t capacity_;
  std::vector<cv::Mat> mats_;
};

} // namespace motiontrack
