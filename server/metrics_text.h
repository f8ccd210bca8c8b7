// The pipeline's metrics in Prometheus text exposition format (served at
// /metrics) and as the periodic one-line-per-stream log summary.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "pipeline/live/live_pipeline.h"

namespace motiontrack {

std::string prometheus_text(const std::vector<StreamMetrics>& streams, int workers);
std::string status_line(const StreamMetrics& m);
// The Preview topic's counters (server/preview_sink.h), appended to /metrics.
std::string preview_prometheus_text(uint64_t published, uint64_t replaced, double encode_ms_mean);
// Faults contained by the pipeline (LivePipeline::faults()), by where.
std::string faults_prometheus_text(const std::map<std::string, uint64_t>& faults);
// The process's heap (net/heap_use.h): in use, and freed but kept.
std::string heap_prometheus_text(size_t in_use, size_t free_kept);

} // namespace motiontrack
