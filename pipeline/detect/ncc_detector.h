// A model-free detector: normalised cross-correlation of a grey template
// with scale search. Needs no files, so the main job runs anywhere. Internal
// to pipeline/: callers use Detector::create().
#pragma once

#include "pipeline/detect/detector.h"

namespace motiontrack {

std::unique_ptr<Detector> make_ncc_detector(const DetectorParams& params);

} // namespace motiontrack
