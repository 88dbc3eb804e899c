// The deterministic traversal simulator (issue 4): our stand-in for the paper's physics
// simulator, giving S_trav and T. A rigid quadruped footprint follows the smoothed path with a
// unicycle pure-pursuit controller; every step its feet, body pose and body clearance are checked
// against the elevation map. docs/traversal.md describes the model and its limits.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "eval/eval.hpp"

namespace trg::eval {

namespace {

constexpr double kMaxTurnRate = 2.0;   // [rad/s]
constexpr double kGoalTolerance = 0.3;  // [m], 2D distance to the path's end
constexpr double kSearchAhead = 2.0;    // [m] of path searched forward for the closest point

double dist3(const Point3& a, const Point3& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
}

double wrap(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}

/// The path in 2D with cumulative arc length, for the controller.
struct Track {
  std::vector<Point2> p;
  std::vector<double> s;  // arc length at each point [m]

  explicit Track(const std::vector<Point3>& path) {
    for (const Point3& q : path) {
      const Point2 v{q.x, q.y};
      if (!p.empty() && std::hypot(v.x - p.back().x, v.y - p.back().y) < 1e-9) continue;
      s.push_back(p.empty() ? 0.0 : s.back() + std::hypot(v.x - p.back().x, v.y - p.back().y));
      p.push_back(v);
    }
  }
  double length() const { return s.back(); }

  Point2 at(double arc) const {
    if (arc <= 0) return p.front();
    if (arc >= length()) return p.back();
    const std::size_t k = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), arc) - s.begin());
    const double t = (arc - s[k - 1]) / (s[k] - s[k - 1]);
    return {p[k - 1].x + t * (p[k].x - p[k - 1].x), p[k - 1].y + t * (p[k].y - p[k - 1].y)};
  }

  /// Arc length of the point closest to q, searching forward from `from` only (at most
  /// kSearchAhead), so that the controller never jumps back or to a later pass nearby.
  double closest(Point2 q, double from) const {
    double best_s = from, best_d = std::numeric_limits<double>::infinity();
    std::size_t k = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), from) - s.begin());
    k = std::max<std::size_t>(k, 1);
    for (; k < p.size(); ++k) {
      const Point2 a = p[k - 1], b = p[k];
      const double dx = b.x - a.x, dy = b.y - a.y, len2 = dx * dx + dy * dy;
      double t = ((q.x - a.x) * dx + (q.y - a.y) * dy) / len2;
      t = std::clamp(t, 0.0, 1.0);
      double arc = s[k - 1] + t * (s[k] - s[k - 1]);
      if (arc < from) {  // stay forward of `from`
        arc = from;
        t = (from - s[k - 1]) / (s[k] - s[k - 1]);
      }
      const double d = std::hypot(a.x + t * dx - q.x, a.y + t * dy - q.y);
      if (d < best_d) best_d = d, best_s = arc;
      if (s[k - 1] > from + kSearchAhead) break;
    }
    return best_s;
  }
};

/// Body frame offsets (forward, left) of the feet and of the points sampled under the body.
struct Footprint {
  std::array<Point2, 4> feet;
  std::vector<Point2> under;
  double sum_x2 = 0, sum_y2 = 0;

  Footprint(double length, double width) {
    const double hx = length / 2, hy = width / 2;
    feet = {Point2{hx, hy}, Point2{hx, -hy}, Point2{-hx, -hy}, Point2{-hx, hy}};
    for (const Point2& f : feet) sum_x2 += f.x * f.x, sum_y2 += f.y * f.y;
    // a 5 x 3 grid of cell centres of the rectangle: all strictly inside it
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 3; ++j) under.push_back({-hx + length * (i + 0.5) / 5, -hy + width * (j + 0.5) / 3});
  }
};

}  // namespace

const char* to_string(TraverseFailure f) {
  switch (f) {
    case TraverseFailure::None: return "";
    case TraverseFailure::EmptyPath: return "empty path";
    case TraverseFailure::OffMap: return "off map";
    case TraverseFailure::UnknownTerrain: return "unknown terrain";
    case TraverseFailure::Step: return "step";
    case TraverseFailure::Roll: return "roll";
    case TraverseFailure::Pitch: return "pitch";
    case TraverseFailure::BodyContact: return "body contact";
    case TraverseFailure::Timeout: return "timeout";
  }
  return "?";
}

TraverseResult traverse(const ElevationMap& map, const Params& params, const std::vector<Point3>& smoothed_path,
                        const TraverseOptions& o) {
  TraverseResult res;
  if (smoothed_path.size() < 2) {
    res.failure = TraverseFailure::EmptyPath;
    return res;
  }
  const Track track(smoothed_path);
  if (track.p.size() < 2) {
    res.failure = TraverseFailure::EmptyPath;
    return res;
  }
  const double l_path = polyline_length(smoothed_path);
  const Footprint fp(params.r_exp, 2 * params.r_robot);
  const double t_max = o.time_factor * l_path / o.speed + 10.0;
  const int max_steps = static_cast<int>(std::ceil(t_max / o.dt));

  // state: the body centre (x, y) and heading; it starts at the path's start facing its first
  // pure-pursuit target
  double x = track.p.front().x, y = track.p.front().y;
  double s_closest = 0;
  double yaw = [&] {
    const Point2 t = track.at(o.lookahead);
    return std::atan2(t.y - y, t.x - x);
  }();

  std::array<double, 4> prev_foot{};
  bool have_prev = false;
  Point3 recorded, last_centre;  // the last centre counted in `travelled`, the last valid centre
  const Point2 end = track.p.back();

  for (int step = 0;; ++step) {
    res.steps = step;
    const double cy = std::cos(yaw), sy = std::sin(yaw);
    const auto world = [&](Point2 b) { return Point2{x + b.x * cy - b.y * sy, y + b.x * sy + b.y * cy}; };

    // the map's edge, by the planners' rule (Params::footprint_on_map): the robot's circle of
    // radius r_robot must lie on the map; a foot beyond the edge stands on the edge's heights
    if (x - params.r_robot < map.x_min() || x + params.r_robot > map.x_max() || y - params.r_robot < map.y_min() ||
        y + params.r_robot > map.y_max()) {
      res.failure = TraverseFailure::OffMap;
      break;
    }
    // feet
    std::array<double, 4> fz{};
    for (int f = 0; f < 4; ++f) {
      Point2 w = world(fp.feet[f]);
      const double e = 0.5 * map.resolution();
      w = {std::clamp(w.x, map.x_min() + e, map.x_max() - e), std::clamp(w.y, map.y_min() + e, map.y_max() - e)};
      const double h = map.height_at(w);
      if (!std::isfinite(h)) {
        res.failure = TraverseFailure::UnknownTerrain;
        break;
      }
      fz[f] = h;
      if (have_prev && std::abs(h - prev_foot[f]) >= params.h_max) {
        res.failure = TraverseFailure::Step;
        break;
      }
    }
    if (res.failure != TraverseFailure::None) break;

    // body plane z = a + b * forward + c * left through the feet (least squares; the feet are
    // symmetric about the centre, so the normal equations decouple)
    double a = 0, b = 0, c = 0;
    for (int f = 0; f < 4; ++f) {
      a += fz[f] / 4;
      b += fz[f] * fp.feet[f].x / fp.sum_x2;
      c += fz[f] * fp.feet[f].y / fp.sum_y2;
    }
    if (std::abs(std::atan(c)) > o.max_roll) {
      res.failure = TraverseFailure::Roll;
      break;
    }
    if (std::abs(std::atan(b)) > o.max_pitch) {
      res.failure = TraverseFailure::Pitch;
      break;
    }
    // body contact: the underside is the feet plane raised by body_clearance
    for (const Point2& u : fp.under) {
      const double h = map.height_at(world(u));
      if (std::isfinite(h) && h > a + b * u.x + c * u.y + o.body_clearance) {
        res.failure = TraverseFailure::BodyContact;
        break;
      }
    }
    if (res.failure != TraverseFailure::None) break;

    // body centre travel, 3D (z = feet-plane height at the centre), measured between points
    // about smoothing_step apart, as L_path is: at 2.5 cm steps the cell-quantised heights would
    // turn a slope into a staircase and count it as extra travel
    last_centre = Point3{x, y, a};
    if (!have_prev) recorded = last_centre;
    if (std::hypot(last_centre.x - recorded.x, last_centre.y - recorded.y) >= params.smoothing_step) {
      res.travelled += dist3(recorded, last_centre);
      recorded = last_centre;
    }
    prev_foot = fz;
    have_prev = true;

    if (std::hypot(end.x - x, end.y - y) <= kGoalTolerance) {
      res.success = true;
      break;
    }
    if (step >= max_steps) {
      res.failure = TraverseFailure::Timeout;
      break;
    }

    // pure pursuit
    s_closest = track.closest({x, y}, s_closest);
    const Point2 target = track.at(s_closest + o.lookahead);
    const double dx = target.x - x, dy = target.y - y, ld = std::hypot(dx, dy);
    const double alpha = ld > 1e-9 ? wrap(std::atan2(dy, dx) - yaw) : 0.0;
    double v = o.speed, w = 0;
    if (std::abs(alpha) > M_PI / 2) {
      v = 0;  // turn in place
      w = std::clamp(alpha / o.dt, -kMaxTurnRate, kMaxTurnRate);
    } else if (ld > 1e-9) {
      w = std::clamp(v * 2 * std::sin(alpha) / ld, -kMaxTurnRate, kMaxTurnRate);
    }
    x += v * std::cos(yaw) * o.dt;
    y += v * std::sin(yaw) * o.dt;
    yaw = wrap(yaw + w * o.dt);
  }
  if (have_prev) res.travelled += dist3(recorded, last_centre);
  res.T = res.travelled > 0 ? std::max(0.0, (res.travelled - l_path) / res.travelled) : 0.0;
  return res;
}

}  // namespace trg::eval
