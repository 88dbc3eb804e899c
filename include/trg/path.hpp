// trg: planned paths, their metrics and moving-average smoothing.
#pragma once

#include <vector>

#include "trg/terrain.hpp"

namespace trg {

/// A polyline through the map. segment_w[k] is the risk weight of the segment from
/// points[k] to points[k+1]; node_ids[k] is the graph node at points[k] (-1 for the start and
/// goal positions, which are joined to the graph).
struct Path {
  std::vector<Point3> points;
  std::vector<double> segment_w;
  std::vector<int> node_ids;
  bool empty() const { return points.empty(); }
};

/// Path metrics of the paper (Sec. IV-B).
struct PathMetrics {
  double length = 0.0;           ///< L_path: sum of 3D segment lengths [m]
  double risk_sum = 0.0;         ///< sum of edge weights along the path
  double normalised_risk = 0.0;  ///< W = risk_sum / L_path (0 for an empty path)
  double direct_distance = 0.0;  ///< straight-line xy distance start -> goal [m]
  int nodes = 0;                 ///< number of waypoints
};

/// Computes the metrics of a path.
PathMetrics path_metrics(const Path& path);

/// 3D polyline length [m].
double polyline_length(const std::vector<Point3>& points);

/// Moving-average smoothing (as the paper applies to every method): resample the polyline at
/// `step` [m], then replace each interior point by the mean of the `window` points around it
/// (the window shrinks symmetrically near the ends, which stay fixed). window <= 1 returns the
/// resampled polyline.
std::vector<Point3> smooth_moving_average(const std::vector<Point3>& points, double step,
                                          int window);

}  // namespace trg
