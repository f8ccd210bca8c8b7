#include "pipeline/detect/detector.h"

#include <stdexcept>

#include "pipeline/detect/nanotrack_detector.h"
#include "pipeline/detect/ncc_detector.h"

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
  Detection best = detector.detect(frame, tmpl, request);
  const Box planned = best.box;
  for (size_t i = 0; i < request.extras.size(); ++i) {
    const SearchRequest::Extra& e = request.extras[i];
    SearchRequest plain;
    plain.centre = plain.window_centre = e.centre;
    plain.prior = e.prior;
    plain.crop_side = e.crop_side > 0 ? e.crop_side : detector.standard_crop_side(plain.prior);
    plain.avoid = request.avoid;
    Detection other = detector.detect(frame, tmpl, plain);
    // The same object found again: the planned search's answer stands, so
    // that searches never trade places on a sub-pixel difference.
    if (other.confidence <= best.confidence || other.confidence <= e.min_score ||
        iou(other.box, planned) >= request.extra_max_overlap)
      continue;
    other.from_extra = int(i);
    best = std::move(other);
  }
  return best;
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
