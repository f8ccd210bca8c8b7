// NanoTrack (v2 or v3): the post-processing; the networks run on a backend
// of pipeline/detect/nanotrack_nets.h. Internal to pipeline/: callers
// use Detector::create().
#pragma once

#include "pipeline/detect/detector.h"

namespace motiontrack {

std::unique_ptr<Detector> make_nanotrack_detector(const DetectorParams& params);
// See resolve_detector_backend().
std::string resolve_nanotrack_backend(const DetectorParams& params, std::string* why);

} // namespace motiontrack
