// The paper's adaptive search region (ASR). Pure functions.
#pragma once

#include <cmath>

namespace motiontrack {

struct SearchRegionParams {
  double theta_v = 4.0; // θv: speed (px per processed frame) at which k = 2
};

// k = 1 + 2·sigmoid(|v| − θv): 1 for a still target, 3 for a fast one.
inline double search_scale_factor(double speed, double theta_v) {
  return 1.0 + 2.0 / (1.0 + std::exp(-(speed - theta_v)));
}

// The context-padded target side sqrt((w+p)(h+p)), p = (w+h)/2. This is also
// exactly the side of NanoTrack's template crop (context amount 0.5).
inline double context_side(double w, double h) {
  const double p = (w + h) / 2;
  return std::sqrt((w + p) * (h + p));
}

// S = k·sqrt((w+p)(h+p)).
inline double search_region_side(double w, double h, double speed, double theta_v) {
  return search_scale_factor(speed, theta_v) * context_side(w, h);
}

} // namespace motiontrack
