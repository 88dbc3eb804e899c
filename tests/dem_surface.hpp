// The terrain surface of a map as the clouds of the point-cloud tests and trg_ground_bench sample
// it: bilinear interpolation between cell centres, clamped at the border (NaN next to unknown
// cells). Shared by tests/test_pointcloud.cpp and bench/ground_filter.cpp.
#pragma once

#include <algorithm>

#include "trg/terrain.hpp"

namespace trg_test {

inline double dem_surface(const trg::ElevationMap& m, double x, double y) {
  const double u = std::clamp((x - m.x_min()) / m.resolution() - 0.5, 0.0, m.cols() - 1.0);
  const double v = std::clamp((m.y_max() - y) / m.resolution() - 0.5, 0.0, m.rows() - 1.0);
  const int c = std::min(static_cast<int>(u), m.cols() - 2), r = std::min(static_cast<int>(v), m.rows() - 2);
  const double fu = u - c, fv = v - r;
  return (1 - fv) * ((1 - fu) * m.at(r, c) + fu * m.at(r, c + 1)) + fv * ((1 - fu) * m.at(r + 1, c) + fu * m.at(r + 1, c + 1));
}

}  // namespace trg_test
