// The least-cost assignment of rows to columns (the Hungarian method): the
// MOT metrics match ground truth to hypotheses with it, the detector-only
// tracker detections to tracks.
#pragma once

#include <vector>

namespace motiontrack {

// The assignment of rows to columns of `cost` (rows × columns, row-major)
// with the most pairs whose cost is finite, and among those the least total
// cost; a non-finite cost is a pair that may not be made. Returns, per row,
// its column or −1.
std::vector<int> min_cost_assignment(const std::vector<double>& cost, int rows, int cols);

} // namespace motiontrack
