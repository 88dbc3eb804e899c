// Path metrics and moving-average smoothing.
#include "trg/path.hpp"

#include <algorithm>
#include <cmath>

namespace trg {

namespace {
double dist3(const Point3& a, const Point3& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}
}  // namespace

double polyline_length(const std::vector<Point3>& points) {
  double len = 0.0;
  for (std::size_t k = 1; k < points.size(); ++k) len += dist3(points[k - 1], points[k]);
  return len;
}

PathMetrics path_metrics(const Path& path) {
  PathMetrics m;
  m.nodes = static_cast<int>(path.points.size());
  m.length = polyline_length(path.points);
  for (double w : path.segment_w) m.risk_sum += w;
  m.normalised_risk = m.length > 0.0 ? m.risk_sum / m.length : 0.0;
  if (!path.points.empty())
    m.direct_distance = std::hypot(path.points.back().x - path.points.front().x,
                                   path.points.back().y - path.points.front().y);
  return m;
}

std::vector<Point3> smooth_moving_average(const std::vector<Point3>& points, double step,
                                          int window) {
  if (points.size() < 2 || !(step > 0.0)) return points;
  // resample at `step` along the 3D polyline, keeping both end points
  std::vector<Point3> res;
  res.push_back(points.front());
  double carry = 0.0;  // distance walked since the last emitted point
  for (std::size_t k = 1; k < points.size(); ++k) {
    const Point3 a = points[k - 1], b = points[k];
    const double len = dist3(a, b);
    double at = step - carry;
    while (at < len) {
      const double t = at / len;
      res.push_back({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), a.z + t * (b.z - a.z)});
      at += step;
    }
    carry = len - (at - step);
  }
  if (dist3(res.back(), points.back()) > 1e-9 * std::max(1.0, step)) res.push_back(points.back());
  else res.back() = points.back();
  if (window <= 1 || res.size() < 3) return res;
  // centred moving average; the window shrinks near the ends so that they stay fixed
  const int n = static_cast<int>(res.size()), half = window / 2;
  std::vector<Point3> out(res.size());
  for (int i = 0; i < n; ++i) {
    const int h = std::min({half, i, n - 1 - i});
    Point3 s{0, 0, 0};
    for (int j = i - h; j <= i + h; ++j) {
      s.x += res[j].x;
      s.y += res[j].y;
      s.z += res[j].z;
    }
    const double c = 2.0 * h + 1.0;
    out[i] = {s.x / c, s.y / c, s.z / c};
  }
  return out;
}

}  // namespace trg
