// PNG plots: the per-frame predicted-centre error of a tracker against the
// zero-velocity prediction, for one sequence (motiontrack-eval --plot); the
// capacity curves of the live pipeline (motiontrack-bench --plot).
#pragma once

#include <string>
#include <vector>

#include "pipeline/eval/protocol.h"

namespace motiontrack::eval {

// Throws std::runtime_error when the file cannot be written.
void write_error_plot(const std::string& file, const std::string& title,
                      const std::vector<TracePoint>& trace);

// One curve: at each number of targets a stream, the most streams in real
// time (they carry streams x per_stream targets together).
struct CapacityPoint {
  int streams = 0, per_stream = 0;
};
struct CapacitySeries {
  std::string name;
  std::vector<CapacityPoint> points;
};

// Targets in real time against streams, one line per series through its
// points in their order, each point marked with its targets a stream. Throws
// std::runtime_error when the file cannot be written.
void write_capacity_plot(const std::string& file, const std::string& title,
                         const std::vector<CapacitySeries>& series);

} // namespace motiontrack::eval
