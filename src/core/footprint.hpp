// Internal to the core: the cells of the robot's footprint circle on a map's grid, the one walk
// that the node check (RiskModel::evaluate_node, eq. 1), explain_stand and traversability share.
#pragma once

#include <algorithm>
#include <cmath>

#include "trg/terrain.hpp"

namespace trg::detail {

/// For each row of `m`'s grid holding cells whose centre lies within `r` of `p`, calls
/// f(row, lo, hi, cy): those cells are columns lo..hi of the row (a non-empty run), and cy is the
/// row's centre y minus p.y. Rows and columns are not clipped to the map (they may lie off it).
template <class F>
void for_each_circle_run(const ElevationMap& m, Point2 p, double r, F&& f) {
  const double res = m.resolution(), r2 = r * r;
  const int r0 = static_cast<int>(std::floor((m.y_max() - (p.y + r)) / res));
  const int r1 = static_cast<int>(std::floor((m.y_max() - (p.y - r)) / res));
  for (int row = r0; row <= r1; ++row) {
    const double cy = m.y_max() - (row + 0.5) * res - p.y;
    const double half2 = r2 - cy * cy;
    if (half2 < 0.0) continue;
    const double half = std::sqrt(half2);
    // columns whose centre x lies in [p.x - half, p.x + half]
    const int lo = static_cast<int>(std::ceil((p.x - half - m.x_min()) / res - 0.5));
    const int hi = static_cast<int>(std::floor((p.x + half - m.x_min()) / res - 0.5));
    if (hi < lo) continue;
    f(row, lo, hi, cy);
  }
}

/// As for_each_circle_run, the runs clipped to the map (only rows and columns on it).
template <class F>
void for_each_circle_run_on_map(const ElevationMap& m, Point2 p, double r, F&& f) {
  for_each_circle_run(m, p, r, [&](int row, int lo, int hi, double cy) {
    if (row < 0 || row >= m.rows()) return;
    lo = std::max(lo, 0), hi = std::min(hi, m.cols() - 1);
    if (lo <= hi) f(row, lo, hi, cy);
  });
}

}  // namespace trg::detail
