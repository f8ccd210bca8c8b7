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

Detection search(Detector& detector, const DetectorFrame& frame, const TargetTemplate& tmpl,
                 const SearchRequest& request) {
  Detection primary = detector.detect(frame, tmpl, request);
  if (!request.second)
    return primary;
  SearchRequest plain;
  plain.centre = plain.window_centre = request.second->centre;
  plain.prior = request.second->prior;
  plain.crop_side = detector.standard_crop_side(plain.prior);
  plain.avoid = request.avoid;
  Detection other = detector.detect(frame, tmpl, plain);
  // The same object found twice: the motion model's answer stands, so that
  // the two searches never trade places on a sub-pixel difference.
  if (other.confidence <= primary.confidence ||
      iou(other.box, primary.box) >= request.second->max_overlap)
    return primary;
  other.from_second = true;
  return other;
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
