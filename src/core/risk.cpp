// Traversal risk (paper Sec. III-A).
#include "trg/risk.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "footprint.hpp"

namespace trg {

const char* to_string(EdgeReject r) {
  switch (r) {
    case EdgeReject::None: return "feasible";
    case EdgeReject::TooFewPoints: return "too few height points in the ellipse";
    case EdgeReject::TooUnknown: return "too much unknown terrain in the ellipse";
    case EdgeReject::TooRough: return "a height point deviates h_max or more from the plane";
    case EdgeReject::TooSteep: return "steeper than atan(h_max / r_robot)";
    case EdgeReject::StepTooHigh: return "a step of h_max or more between neighbouring cells";
    case EdgeReject::OffMap: return "the ellipse leaves the map";
    case EdgeReject::InZone: return "the ellipse meets a keep-out zone or leaves the allowed area";
  }
  return "?";
}

RiskModel::RiskModel(const ElevationMap& map, const Params& params, const ZoneMask* zones)
    : map_(&map), params_(params), zones_(zones) {
  params_.validate();
  if (map.empty()) throw ParamError("the map is empty");
  if (zones_ && !zones_->empty() && !zones_->fits(map)) throw ParamError("the zones do not lie on the map's grid");
  if (params_.r_robot < map.resolution())
    throw ParamError("parameter r_robot = " + std::to_string(params_.r_robot) +
                     ": must be at least the map resolution (" + std::to_string(map.resolution()) +
                     " m), or the node circle holds no height points");
  // parameters that size the work of every check, against this map
  const double res = map.resolution();
  if (params_.r_robot > kMaxRadiusCells * res)
    throw ParamError("parameter r_robot = " + std::to_string(params_.r_robot) + ": must be at most " +
                     std::to_string(static_cast<int>(kMaxRadiusCells)) + " map cells (" + std::to_string(kMaxRadiusCells * res) +
                     " m): each node check reads its whole circle");
  if (params_.r_exp > kMaxRadiusCells * res)
    throw ParamError("parameter r_exp = " + std::to_string(params_.r_exp) + ": must be at most " +
                     std::to_string(static_cast<int>(kMaxRadiusCells)) + " map cells (" + std::to_string(kMaxRadiusCells * res) +
                     " m): each edge check reads its whole ellipse");
  if (params_.smoothing_step < 0.1 * res * (1 - 1e-9))
    throw ParamError("parameter smoothing_step = " + std::to_string(params_.smoothing_step) +
                     ": must be at least a tenth of the map resolution (" + std::to_string(0.1 * res) + " m)");
  const double cells = std::ceil(params_.r_robot / res) + 1;
  scratch_.reserve(static_cast<std::size_t>((2 * cells + 1) * (2 * cells + 1)));
}

NodeEval RiskModel::evaluate_node(Point2 p) const {
  const ElevationMap& m = *map_;
  const ZoneMask* const zones = zones_ && !zones_->empty() ? zones_ : nullptr;
  const double r = params_.r_robot;
  scratch_.clear();
  int total = 0;
  // the circle reaches past the map's edge
  const bool outside = p.x - r < m.x_min() || p.x + r > m.x_max() || p.y - r < m.y_min() || p.y + r > m.y_max();
  bool in_zone = false;  // a cell of the circle is forbidden by the zones
  detail::for_each_circle_run(m, p, r, [&](int row, int lo, int hi, double) {
    total += hi - lo + 1;
    if (zones && !in_zone)
      for (int col = lo; col <= hi; ++col)
        if (zones->forbidden(row, col)) {
          in_zone = true;
          break;
        }
    if (row < 0 || row >= m.rows()) return;
    const float* line = m.row_data(row);
    for (int col = std::max(lo, 0), end = std::min(hi, m.cols() - 1); col <= end; ++col)
      if (!std::isnan(line[col])) scratch_.push_back(line[col]);
  });
  NodeEval out;
  out.z = std::numeric_limits<double>::quiet_NaN();
  out.off_map = outside;
  out.in_zone = in_zone;
  if (total == 0) return out;
  out.known_fraction = static_cast<double>(scratch_.size()) / total;
  if (scratch_.empty()) return out;
  // median of the known heights: the middle value, the lower one for an even count, so that it
  // is always a measured height (the mean of the two middle values would let a circle that
  // straddles a step of up to 2 h_max pass as stable)
  const std::size_t mid = (scratch_.size() - 1) / 2;
  std::nth_element(scratch_.begin(), scratch_.begin() + mid, scratch_.end());
  const double median = scratch_[mid];
  out.z = median;
  double deviation = 0.0;  // the largest |h - median| (every known h is within h_max: stable)
  for (const float h : scratch_) deviation = std::max(deviation, std::abs(h - median));
  out.max_deviation = deviation;
  if (out.known_fraction < params_.min_known_fraction) return out;
  if (outside && params_.footprint_on_map) return out;  // the map's edge is not ground
  if (in_zone) return out;                              // a keep-out zone, or outside the allowed area
  out.stable = deviation < params_.h_max;
  return out;
}

EdgeEval RiskModel::evaluate_edge(const Point3& a, const Point3& b, EdgeMode mode) const {
  const bool score = mode == EdgeMode::Score;  // go on past a failed condition, to score the risk
  EdgeEval out;
  const ZoneMask* const zones = zones_ && !zones_->empty() ? zones_ : nullptr;
  const double dx = b.x - a.x, dy = b.y - a.y, dz = b.z - a.z;
  const double dxy = std::hypot(dx, dy);
  out.d = std::sqrt(dxy * dxy + dz * dz);
  // (iii) eq. 3: atan(|dz| / dxy) < atan(h_max / r_robot)  <=>  |dz| r_robot < h_max dxy
  if (!(std::abs(dz) * params_.r_robot < params_.h_max * dxy)) {
    out.reject = EdgeReject::TooSteep;
    if (!score) return out;
  }
  // ellipse with foci a, b and semi-minor axis r_robot: |q - a| + |q - b| <= 2 A
  const ElevationMap& m = *map_;
  const double res = m.resolution();
  const double semi_major = std::sqrt(params_.r_robot * params_.r_robot + 0.25 * dxy * dxy);
  const double mx = 0.5 * (a.x + b.x), my = 0.5 * (a.y + b.y);
  const int r0 = static_cast<int>(std::floor((m.y_max() - (my + semi_major)) / res));
  const int r1 = static_cast<int>(std::floor((m.y_max() - (my - semi_major)) / res));
  // Per row, the cells whose centre lies in the ellipse form one run of columns: solve the
  // ellipse equation (X c + Y s)^2 / A^2 + (-X s + Y c)^2 / B^2 <= 1 for X at the row's Y.
  const double cphi = dxy > 0 ? dx / dxy : 1.0, sphi = dxy > 0 ? dy / dxy : 0.0;
  const double ia2 = 1.0 / (semi_major * semi_major), ib2 = 1.0 / (params_.r_robot * params_.r_robot);
  const double qa = cphi * cphi * ia2 + sphi * sphi * ib2;
  const double qb_per_y = 2.0 * cphi * sphi * (ia2 - ib2);
  const double qc_per_y2 = sphi * sphi * ia2 + cphi * cphi * ib2;
  // the map's edge: the ellipse's bounding box (half-widths from its axes) must lie on the map
  if (params_.footprint_on_map) {
    const double B = params_.r_robot;
    const double hx = std::sqrt(semi_major * semi_major * cphi * cphi + B * B * sphi * sphi);
    const double hy = std::sqrt(semi_major * semi_major * sphi * sphi + B * B * cphi * cphi);
    if (mx - hx < m.x_min() || mx + hx > m.x_max() || my - hy < m.y_min() || my + hy > m.y_max()) {
      if (out.reject == EdgeReject::None) out.reject = EdgeReject::OffMap;
      if (!score) return out;
    }
  }
  // points relative to a, for numerical stability, as three float arrays (x | y | z) so that
  // the deviation test below vectorises; sums for the PCA covariance
  const std::size_t cap = static_cast<std::size_t>(r1 - r0 + 1) *
                          static_cast<std::size_t>(2.0 * semi_major / res + 3.0);
  if (edge_scratch_.size() < 3 * cap) edge_scratch_.resize(3 * cap);
  float* const xs = edge_scratch_.data();
  float* const ys = xs + cap;
  float* const zs = ys + cap;
  int n = 0;
  int total = 0;
  double sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
  const bool step_check = params_.step_check;
  const float hmax = static_cast<float>(params_.h_max);
  int prev_lo = 1, prev_hi = 0;  // column run of the previous row (empty: lo > hi)
  for (int row = r0; row <= r1; ++row) {
    const double qy = m.y_max() - (row + 0.5) * res;
    const double Y = qy - my;
    const double qb = qb_per_y * Y, qc = qc_per_y2 * Y * Y - 1.0;
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc < 0.0) {
      prev_lo = 1, prev_hi = 0;
      continue;
    }
    const double sq = std::sqrt(disc);
    const double x_lo = mx + (-qb - sq) / (2.0 * qa), x_hi = mx + (-qb + sq) / (2.0 * qa);
    const int lo = static_cast<int>(std::ceil((x_lo - m.x_min()) / res - 0.5));
    const int hi = static_cast<int>(std::floor((x_hi - m.x_min()) / res - 0.5));
    if (hi < lo) {
      prev_lo = 1, prev_hi = 0;
      continue;
    }
    total += hi - lo + 1;
    if (zones && out.reject == EdgeReject::None)
      for (int col = lo; col <= hi; ++col)
        if (zones->forbidden(row, col)) {
          out.reject = EdgeReject::InZone;
          if (!score) return out;
          break;
        }
    if (row < 0 || row >= m.rows()) {
      prev_lo = 1, prev_hi = 0;
      continue;
    }
    const float* line = m.row_data(row);
    // the row to the north, for the step check (the cell to the west is line[col - 1])
    const float* north = row > 0 ? m.row_data(row - 1) : nullptr;
    const double py = qy - a.y;
    const int first = std::max(lo, 0);
    for (int col = first, end = std::min(hi, m.cols() - 1); col <= end; ++col) {
      const float h = line[col];
      if (std::isnan(h)) continue;
      if (step_check && out.reject == EdgeReject::None) {
        // neighbours inside the ellipse: west in this run, north if that row's run covers col
        const bool west_in = col > first, north_in = north && row > r0 && col >= prev_lo && col <= prev_hi;
        if ((west_in && std::abs(h - line[col - 1]) >= hmax) || (north_in && std::abs(h - north[col]) >= hmax)) {
          out.reject = EdgeReject::StepTooHigh;
          if (!score) return out;
        }
      }
      const double px = m.x_min() + (col + 0.5) * res - a.x, pz = h - a.z;
      xs[n] = static_cast<float>(px);
      ys[n] = static_cast<float>(py);
      zs[n] = static_cast<float>(pz);
      ++n;
      sx += px; sy += py; sz += pz;
      sxx += px * px; sxy += px * py; sxz += px * pz;
      syy += py * py; syz += py * pz; szz += pz * pz;
    }
    prev_lo = lo;
    prev_hi = hi;
  }
  out.points = n;
  if (n <= 3) {  // (i) more than three height points (no plane to score either)
    out.reject = EdgeReject::TooFewPoints;
    return out;
  }
  if (static_cast<double>(n) < params_.min_known_fraction * total) {
    if (out.reject == EdgeReject::None) out.reject = EdgeReject::TooUnknown;
    if (!score) return out;
  }
  // PCA plane: normal = eigenvector of the smallest eigenvalue of the covariance
  const Eigen::Vector3d mean(sx / n, sy / n, sz / n);
  Eigen::Matrix3d cov;
  cov(0, 0) = sxx / n - mean.x() * mean.x();
  cov(1, 1) = syy / n - mean.y() * mean.y();
  cov(2, 2) = szz / n - mean.z() * mean.z();
  cov(0, 1) = cov(1, 0) = sxy / n - mean.x() * mean.y();
  cov(0, 2) = cov(2, 0) = sxz / n - mean.x() * mean.z();
  cov(1, 2) = cov(2, 1) = syz / n - mean.y() * mean.z();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  Eigen::Vector3d normal = eig.eigenvectors().col(0).normalized();
  if (normal.z() < 0) normal = -normal;
  // (ii) every height point within h_max of the plane
  const float nx = static_cast<float>(normal.x()), ny = static_cast<float>(normal.y()),
              nz = static_cast<float>(normal.z());
  const float offset = static_cast<float>(normal.dot(mean));
  float worst = 0.0f;
  for (int k = 0; k < n; ++k)
    worst = std::max(worst, std::abs(nx * xs[k] + ny * ys[k] + nz * zs[k] - offset));
  if (!(worst < params_.h_max)) {
    if (out.reject == EdgeReject::None) out.reject = EdgeReject::TooRough;
    if (!score) return out;
  }
  // eq. 4: e_lon = chord projected onto the plane, e_lat = n x e_lon, R_dir = |e_dir . g|
  const Eigen::Vector3d chord(dx, dy, dz);
  Eigen::Vector3d e_lon = chord - chord.dot(normal) * normal;
  const double len = e_lon.norm();
  if (len < 1e-12) {
    // a degenerate chord (a == b): take the plane's steepest direction, the worst case
    e_lon = Eigen::Vector3d(0, 0, 1) - normal.z() * normal;
    if (e_lon.norm() < 1e-12) e_lon = Eigen::Vector3d(1, 0, 0);
  }
  e_lon.normalize();
  const Eigen::Vector3d e_lat = normal.cross(e_lon).normalized();
  out.r_lon = std::abs(e_lon.z());
  out.r_lat = std::abs(e_lat.z());
  out.w = params_.gamma * out.r_lon + (1.0 - params_.gamma) * out.r_lat;
  // avoid zones: the share of the segment inside each, by its factor (samples every half cell)
  if (zones && zones->has_avoid()) {
    const int samples = std::max(2, static_cast<int>(std::ceil(dxy / (0.5 * res))) + 1);
    double sum = 0.0;
    for (int k = 0; k < samples; ++k) {
      const double t = (k + 0.5) / samples;
      const Cell c = m.cell_of({a.x + t * dx, a.y + t * dy});
      sum += zones->avoid(c.row, c.col);
    }
    out.avoid = sum / samples;
  }
  return out;
}

}  // namespace trg

namespace trg {

const char* to_string(SegmentZone z) {
  switch (z) {
    case SegmentZone::None: return "none";
    case SegmentZone::Avoid: return "avoid";
    case SegmentZone::Forbidden: return "forbidden";
  }
  return "?";
}

PathRisk path_risk(const std::vector<Point3>& points, const RiskModel& risk) {
  PathRisk out;
  out.node_margin.reserve(points.size());
  if (points.size() >= 2) out.segments.reserve(points.size() - 1);
  // point k, then the segment that ends there: the segment's ellipse reads mostly the map rows
  // its two end circles have just brought into the cache (memory-bound on a big map: a pass
  // over all points and then one over all segments read every row twice from memory)
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Point3& p = points[k];
    const NodeEval ne = risk.evaluate_node({p.x, p.y});
    out.node_margin.push_back(std::isnan(ne.z) ? std::numeric_limits<double>::quiet_NaN()
                                               : risk.params().h_max - ne.max_deviation);
    if (k == 0) continue;
    const Point3 &a = points[k - 1], &b = points[k];
    SegmentRisk s;
    if (std::hypot(b.x - a.x, b.y - a.y) > 0.0) {
      const EdgeEval ev = risk.evaluate_edge(a, b, EdgeMode::Score);
      s.r_lon = ev.r_lon;
      s.r_lat = ev.r_lat;
      // e_lon, e_lat and the plane's normal n are orthonormal: R_lon^2 + R_lat^2 = 1 - n_z^2
      s.slope_deg = std::asin(std::min(1.0, std::hypot(ev.r_lon, ev.r_lat))) * 180.0 / M_PI;
      s.w = ev.w;
      s.avoid = ev.avoid;
      s.zone = ev.reject == EdgeReject::InZone ? SegmentZone::Forbidden
               : ev.avoid > 0.0                ? SegmentZone::Avoid
                                               : SegmentZone::None;
    }
    out.segments.push_back(s);
  }
  return out;
}

}  // namespace trg
