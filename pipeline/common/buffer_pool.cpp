#include "pipeline/common/buffer_pool.h"

#include <algorithm>

namespace motiontrack {

namespace {

// Only the pool refers to the buffer. The acquire load pairs with the
// acquire-release decrement of OpenCV's CV_XADD in the thread that dropped
// the last other reference: whatever it read of the pixels happens before
// this thread writes them again.
bool held_by_pool_alone(const cv::Mat& m) {
  return m.u != nullptr && __atomic_load_n(&m.u->refcount, __ATOMIC_ACQUIRE) == 1;
}

} // namespace

cv::Mat BufferPool::with_slack(cv::Size size, int type) {
  const size_t row = size_t(std::max(1, size.width)) * CV_ELEM_SIZE(type);
  const int spare = int((kSlack + row - 1) / row);
  return cv::Mat(size.height + spare, size.width, type).rowRange(0, size.height);
}

cv::Mat BufferPool::acquire(cv::Size size, int type) {
  for (const cv::Mat& m : mats_)
    if (m.size() == size && m.type() == type && held_by_pool_alone(m))
      return m;
  cv::Mat fresh = with_slack(size, type);
  if (mats_.size() < capacity_) {
    mats_.push_back(fresh);
    return fresh;
  }
  // Full: a free buffer of another size gives its place to the size asked
  // for now (the source reopened at a new size). Not earlier: a thread that
  // crops at two sizes keeps buffers of both.
  for (cv::Mat& m : mats_)
    if (held_by_pool_alone(m)) {
      m = fresh;
      break;
    }
  return fresh;
}

} // namespace motiontrack
