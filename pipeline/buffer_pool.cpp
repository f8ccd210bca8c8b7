#include "pipeline/buffer_pool.h"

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

cv::Mat BufferPool::acquire(cv::Size size, int type) {
  for (size_t i = 0; i < mats_.size(); ++i) {
    cv::Mat& m = mats_[i];
    if (!held_by_pool_alone(m))
      continue;
    if (m.size() == size && m.type() == type)
      return m;
    // A free buffer of another size (the source reopened at a new size):
    // its place goes to the frames of the size read now.
    mats_.erase(mats_.begin() + std::ptrdiff_t(i--));
  }
  cv::Mat fresh(size, type);
  if (mats_.size() < capacity_)
    mats_.push_back(fresh);
  return fresh;
}

} // namespace motiontrack
