#include "pipeline/motion/stream_motion.h"

#include <stdexcept>

namespace motiontrack {

StreamMotion::StreamMotion(const CameraMotionParams& params, bool decouple, int reference_interval)
    : motion_(params), decouple_(decouple), interval_(reference_interval) {
  if (interval_ < 1)
    throw std::invalid_argument("reference_interval must be >= 1");
}

const std::vector<Box>& StreamMotion::exclusion(int64_t k) const {
  return k < 2 ? initial_ : after_[size_t((k - 2) % 4)];
}

void StreamMotion::record(int64_t k, std::vector<Box> boxes) {
  after_[size_t(k % 4)] = std::move(boxes);
}

Correspondences StreamMotion::correspond(const cv::Mat& bgr, const std::vector<Box>& exclude) {
  if (!decouple_)
    return {};
  return motion_.correspond(bgr, exclude);
}

MotionEstimate StreamMotion::fit(const Correspondences& c, const std::vector<Box>& exclude) {
  if (!decouple_)
    return {};
  MotionEstimate est = motion_.fit(c);
  // The slice hand-over: every n frames this frame becomes the reference.
  if (c.is_reference) {
    frames_in_slice_ = 0;
  } else if (++frames_in_slice_ >= interval_) {
    motion_.promote_current(exclude);
    est.reference_after = true;
    frames_in_slice_ = 0;
  }
  return est;
}

} // namespace motiontrack
