// NanoTrack (v2 or v3) through OpenCV DNN. Internal to pipeline/: callers
// use Detector::create().
#pragma once

#include "pipeline/detector.h"

namespace motiontrack {

std::unique_ptr<Detector> make_nanotrack_detector(const DetectorParams& params);

} // namespace motiontrack
