// Can the robot stand here; why not; the nearest place it can (trg/standing.hpp).
#include "trg/standing.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "footprint.hpp"

namespace trg {

double max_slope_deg(const Params& p) { return std::atan(p.h_max / p.r_robot) * 180.0 / M_PI; }

const char* to_string(StandVerdict v) {
  switch (v) {
    case StandVerdict::Standable: return "standable";
    case StandVerdict::OffMap: return "off_map";
    case StandVerdict::FootprintOffMap: return "footprint_off_map";
    case StandVerdict::TooUnknown: return "too_unknown";
    case StandVerdict::InZone: return "in_zone";
    case StandVerdict::TooRough: return "too_rough";
  }
  return "?";
}

StandReport explain_stand(const RiskModel& risk, Point2 p) {
  const ElevationMap& m = risk.map();
  const Params& prm = risk.params();
  StandReport out;
  out.p = p;
  out.params = prm;
  out.z = std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
    out.point_off_map_by = out.off_map_by = std::numeric_limits<double>::infinity();
    return out;
  }
  const double r = prm.r_robot;
  const double dx = std::max({m.x_min() - p.x, p.x - m.x_max(), 0.0}), dy = std::max({m.y_min() - p.y, p.y - m.y_max(), 0.0});
  out.point_off_map_by = std::hypot(dx, dy);
  out.off_map_by = std::max({m.x_min() - (p.x - r), (p.x + r) - m.x_max(), m.y_min() - (p.y - r), (p.y + r) - m.y_max(), 0.0});
  const NodeEval ne = risk.evaluate_node(p);
  out.known_fraction = ne.known_fraction;
  out.z = ne.z;
  if (!m.contains(p)) return out;  // OffMap, as Planner::attach
  out.spread = ne.max_deviation;
  // the slope of the least-squares plane through the circle's known heights and their largest
  // distance from it (cells whose centre lies within r_robot of p, as evaluate_node)
  if (std::isfinite(ne.z)) {
    const auto for_each_height = [&](auto&& f) {  // f(x - p.x, y - p.y, h - median)
      detail::for_each_circle_run_on_map(m, p, r, [&](int row, int lo, int hi, double cy) {
        for (int col = lo; col <= hi; ++col)
          if (const float h = m.at(row, col); !std::isnan(h)) f(m.x_min() + (col + 0.5) * m.resolution() - p.x, cy, h - ne.z);
      });
    };
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    int n = 0;
    for_each_height([&](double x, double y, double dz) {
      const Eigen::Vector3d a(x, y, 1.0);
      ata += a * a.transpose();
      atb += a * dz;
      ++n;
    });
    const Eigen::Vector3d plane = ata.ldlt().solve(atb);  // dz = a x + b y + c
    if (n >= 3 && plane.allFinite()) {
      out.slope_deg = std::atan(std::hypot(plane.x(), plane.y())) * 180.0 / M_PI;
      for_each_height([&](double x, double y, double dz) {
        out.off_plane = std::max(out.off_plane, std::abs(dz - (plane.x() * x + plane.y() * y + plane.z())));
      });
    }
  }
  if (ne.off_map && prm.footprint_on_map) out.verdict = StandVerdict::FootprintOffMap;
  else if (ne.known_fraction < prm.min_known_fraction) out.verdict = StandVerdict::TooUnknown;
  else if (ne.stable) out.verdict = StandVerdict::Standable;
  else if (ne.in_zone) out.verdict = StandVerdict::InZone;
  else out.verdict = StandVerdict::TooRough;
  return out;
}

namespace {
std::string format(const char* f, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, f, args...);
  return buf;
}
}  // namespace

std::string describe(const StandReport& r) {
  const Params& p = r.params;
  switch (r.verdict) {
    case StandVerdict::Standable: return "the robot can stand here";
    case StandVerdict::OffMap:
      if (!std::isfinite(r.point_off_map_by)) return "not a finite point";
      if (r.point_off_map_by <= 0.0) return "on the map's edge, not on the map";  // x == x_max or y == y_min
      return format("off the map by %.2f m", r.point_off_map_by);
    case StandVerdict::FootprintOffMap:
      return format("the robot's footprint (r_robot = %.2f m) reaches %.2f m past the map's edge; the edge of a map is "
                    "not known ground",
                    p.r_robot, r.off_map_by);
    case StandVerdict::TooUnknown:
      return format("only %.0f %% of the ground under the robot (r_robot = %.2f m) is known, less than min_known_fraction "
                    "= %.0f %%",
                    100.0 * r.known_fraction, p.r_robot, 100.0 * p.min_known_fraction);
    case StandVerdict::InZone: return "the robot's footprint meets a keep-out zone or leaves the allowed area";
    case StandVerdict::TooRough: {
      std::string s = format("the ground under the robot (r_robot = %.2f m) varies by %.2f m, more than h_max = %.2f m",
                             p.r_robot, r.spread, p.h_max);
      const double climb = max_slope_deg(p);
      if (r.off_plane < 0.5 * p.h_max)  // the ground is a plane: too steep
        s += format("; slope %.1f deg, more than the %.1f deg the robot climbs (atan(h_max / r_robot))", r.slope_deg, climb);
      else  // a step, a wall, rocks: heights far off any plane
        s += format("; a step or rough ground: heights up to %.2f m off the plane that fits it best", r.off_plane);
      return s;
    }
  }
  return "?";
}

namespace {
/// The nearest standable lattice point within `radius` of p, on the finest lattice the budget allows.
std::optional<StandablePoint> lattice_search(const RiskModel& risk, Point2 p, double radius) {
  const ElevationMap& m = risk.map();
  // the work: at most 1e6 candidates and about 2e8 cells read in all
  const double res = m.resolution(), r = risk.params().r_robot;
  const double circle_cells = std::max(1.0, M_PI * (r / res) * (r / res));
  const double max_candidates = std::clamp(2e8 / circle_cells, 1000.0, 1e6);
  const double step = std::max(res, radius * std::sqrt(M_PI / max_candidates));
  const int k = static_cast<int>(std::floor(radius / step));
  if (k == 0) return std::nullopt;
  // lattice offsets within the radius whose footprint can lie on the map, nearest first
  struct Offset {
    long long d2;
    int i, j;
  };
  std::vector<Offset> offsets;
  const long long k2 = static_cast<long long>(k) * k;
  for (int j = -k; j <= k; ++j) {
    const double y = p.y + j * step;
    if (y - r < m.y_min() - step || y + r > m.y_max() + step) continue;
    for (int i = -k; i <= k; ++i) {
      const long long d2 = static_cast<long long>(i) * i + static_cast<long long>(j) * j;
      if (d2 == 0 || d2 > k2) continue;
      const double x = p.x + i * step;
      if (x - r < m.x_min() - step || x + r > m.x_max() + step) continue;
      offsets.push_back({d2, i, j});
    }
  }
  std::sort(offsets.begin(), offsets.end(),
            [](const Offset& a, const Offset& b) { return a.d2 != b.d2 ? a.d2 < b.d2 : a.j != b.j ? a.j < b.j : a.i < b.i; });
  for (const Offset& o : offsets) {
    const Point2 q{p.x + o.i * step, p.y + o.j * step};
    const NodeEval ne = risk.evaluate_node(q);
    if (ne.stable && m.contains(q)) return StandablePoint{q, step * std::sqrt(static_cast<double>(o.d2))};
  }
  return std::nullopt;
}
}  // namespace

std::optional<StandablePoint> nearest_standable(const RiskModel& risk, Point2 p, double radius) {
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !(radius >= 0.0)) return std::nullopt;
  if (explain_stand(risk, p).standable()) return StandablePoint{p, 0.0};
  // no farther than the map's farthest corner
  const ElevationMap& m = risk.map();
  radius = std::min(radius, std::hypot(std::max(std::abs(p.x - m.x_min()), std::abs(p.x - m.x_max())),
                                       std::max(std::abs(p.y - m.y_min()), std::abs(p.y - m.y_max()))));
  // growing radii (1 m or 20 cells, then 4 times more each pass): a near point is found on a fine
  // lattice even when the radius is big; the work grows with the radius reached
  const double first = std::max(1.0, 20.0 * risk.map().resolution());
  for (double r = std::min(first, radius);; r = std::min(4.0 * r, radius)) {
    if (auto found = lattice_search(risk, p, r)) return found;
    if (r >= radius) return std::nullopt;
  }
}

std::vector<float> traversability(const RiskModel& risk, const Graph& graph) {
  const ElevationMap& m = risk.map();
  const double r = risk.params().r_robot;
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> out(static_cast<std::size_t>(m.rows()) * m.cols(), inf);
  // the nodes: their best edge over the cells of their circle
  for (int n = 0; n < graph.node_count(); ++n) {
    const Node& node = graph.node(n);
    if (node.state != NodeState::Valid) continue;
    float best = inf;
    bool any = false;
    graph.for_each_edge(n, [&](int e, int) {
      best = std::min(best, static_cast<float>(graph.edge(e).w));
      any = true;
    });
    if (!any) best = 0.0f;
    detail::for_each_circle_run_on_map(m, {node.p.x, node.p.y}, r, [&](int row, int lo, int hi, double) {
      float* line = out.data() + static_cast<std::size_t>(row) * m.cols();
      for (int col = lo; col <= hi; ++col) line[col] = std::min(line[col], best);
    });
  }
  // the cells no node covers: can the robot stand there at all
  for (int row = 0; row < m.rows(); ++row)
    for (int col = 0; col < m.cols(); ++col) {
      float& v = out[static_cast<std::size_t>(row) * m.cols() + col];
      if (std::isnan(m.at(row, col))) v = std::numeric_limits<float>::quiet_NaN();
      else if (v == inf) v = risk.evaluate_node(m.center_of({row, col})).stable ? kNotReached : kNotStandable;
    }
  return out;
}

}  // namespace trg
