// The pipeline's metrics in Prometheus text exposition format (served at
// /metrics) and as the periodic one-line-per-stream log summary.
#pragma once

#include <string>
#include <vector>

#include "pipeline/live/live_pipeline.h"

namespace motiontrack {

std::string prometheus_text(const std::vector<StreamMetrics>& streams, int workers);
std::string status_line(const StreamMetrics& m);

} // namespace motiontrack
