#include "pipeline/detector.h"

#include <stdexcept>

#include "pipeline/nanotrack_detector.h"
#include "pipeline/ncc_detector.h"

namespace motiontrack {

std::unique_ptr<Detector> Detector::create(const DetectorParams& params) {
  switch (params.kind) {
  case DetectorKind::NanoTrackV2:
  case DetectorKind::NanoTrackV3:
    return make_nanotrack_detector(params);
  case DetectorKind::Ncc:
    return make_ncc_detector(params);
  }
  throw std::logic_error("unknown detector kind");
}

std::string resolve_detector_backend(const DetectorParams& params, std::string* why) {
  if (params.kind == DetectorKind::Ncc)
    return {};
  return resolve_nanotrack_backend(params, why);
}

std::string to_string(DetectorKind kind) {
  switch (kind) {
  case DetectorKind::NanoTrackV2:
    return "nanotrack-v2";
  case DetectorKind::NanoTrackV3:
    return "nanotrack-v3";
  case DetectorKind::Ncc:
    return "ncc";
  }
  return "?";
}

DetectorKind parse_detector_kind(const std::string& name) {
  if (name == "nanotrack-v2")
    return DetectorKind::NanoTrackV2;
  if (name == "nanotrack-v3")
    return DetectorKind::NanoTrackV3;
  if (name == "ncc")
    return DetectorKind::Ncc;
  throw std::invalid_argument("unknown detector '" + name +
                              "' (expected nanotrack-v2, nanotrack-v3 or ncc)");
}

} // namespace motiontrack
