// A PNG line plot of the per-frame predicted-centre error of a tracker
// against the zero-velocity prediction, for one sequence (--plot).
#pragma once

#include <string>
#include <vector>

#include "pipeline/eval/protocol.h"

namespace motiontrack::eval {

// Throws std::runtime_error when the file cannot be written.
void write_error_plot(const std::string& file, const std::string& title,
                      const std::vector<TracePoint>& trace);

} // namespace motiontrack::eval
