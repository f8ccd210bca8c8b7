#include "pipeline/common/assignment.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace motiontrack {
namespace {

// The Hungarian method on a square n × n matrix of finite costs (row-major):
// the column of each row in an assignment of least total cost.
std::vector<int> hungarian(const std::vector<double>& a, int n) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0), v(n + 1, 0);
  std::vector<int> p(n + 1, 0), way(n + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(n + 1, inf);
    std::vector<char> used(n + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= n; ++j) {
        if (used[j])
          continue;
        const double cur = a[size_t(i0 - 1) * n + (j - 1)] - u[i0] - v[j];
        if (cur < minv[j])
          minv[j] = cur, way[j] = j0;
        if (minv[j] < delta)
          delta = minv[j], j1 = j;
      }
      for (int j = 0; j <= n; ++j) {
        if (used[j])
          u[p[j]] += delta, v[j] -= delta;
        else
          minv[j] -= delta;
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> column(n, -1);
  for (int j = 1; j <= n; ++j)
    if (p[j] > 0)
      column[p[j] - 1] = j - 1;
  return column;
}

} // namespace

std::vector<int> min_cost_assignment(const std::vector<double>& cost, int rows, int cols) {
  const int n = std::max(rows, cols);
  std::vector<int> out(rows, -1);
  if (n == 0)
    return out;
  // A pair that may not be made, and a padding row or column, cost more
  // than every pair that may be made together: the most pairs come first.
  double big = 1;
  for (const double c : cost)
    if (std::isfinite(c))
      big += std::abs(c);
  std::vector<double> square(size_t(n) * n, big);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (const double v = cost[size_t(r) * cols + c]; std::isfinite(v))
        square[size_t(r) * n + c] = v;
  const std::vector<int> column = hungarian(square, n);
  for (int r = 0; r < rows; ++r)
    if (column[r] >= 0 && column[r] < cols && std::isfinite(cost[size_t(r) * cols + column[r]]))
      out[r] = column[r];
  return out;
}

} // namespace motiontrack
