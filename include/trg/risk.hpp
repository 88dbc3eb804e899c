// trg: traversal risk of the terrain (paper Sec. III-A): node stability (eq. 1), edge
// feasibility (conditions i-iii, eq. 3) and edge risk (eq. 4).
#pragma once

#include <vector>

#include "trg/params.hpp"
#include "trg/terrain.hpp"
#include "trg/zones.hpp"

namespace trg {

/// Outcome of the stability test of a node circle (eq. 1).
struct NodeEval {
  bool stable = false;        ///< g: every known height in the circle is within h_max of the median
  double z = 0.0;             ///< median height of the circle [m] (NaN when nothing is known)
  double known_fraction = 0;  ///< known cells / cells in the circle (off-map cells are unknown)
  bool off_map = false;       ///< part of the circle lies off the map (then not stable, Params::footprint_on_map)
  bool in_zone = false;       ///< the circle meets a keep-out zone or leaves the allowed area (then not stable)
  double max_deviation = 0.0; ///< the largest |h - median| of the circle's known heights [m]; stable needs < h_max
};

/// Why an edge cannot be wired (or None when it can).
enum class EdgeReject {
  None,
  TooFewPoints,  ///< (i) the ellipse holds three height points or fewer
  TooUnknown,    ///< the ellipse has less than min_known_fraction of its cells known
  TooRough,      ///< (ii) a height point deviates h_max or more from the PCA plane
  StepTooHigh,   ///< neighbouring cells differ by h_max or more (Params::step_check)
  TooSteep,      ///< (iii) eq. 3: the slope between the nodes reaches atan(h_max / r_robot)
  OffMap,        ///< part of the ellipse lies off the map (Params::footprint_on_map)
  InZone,        ///< the ellipse meets a keep-out zone or leaves the allowed area
};

/// Feasibility and risk of an edge between two positions (eq. 3-4).
struct EdgeEval {
  EdgeReject reject = EdgeReject::None;
  double d = 0.0;      ///< |p_i - p_j| [m] (3D)
  double w = 0.0;      ///< gamma R_lon + (1 - gamma) R_lat (eq. 4)
  double r_lon = 0.0;  ///< |e_lon . g|
  double r_lat = 0.0;  ///< |e_lat . g|
  int points = 0;      ///< known height points inside the ellipse
  double avoid = 0.0;  ///< avoid zones: the cost is multiplied by 1 + avoid (factor x share of the length inside)
  bool feasible() const { return reject == EdgeReject::None; }
};

/// Check: stop at the first failed condition (what the planner needs). Score: compute the risk
/// w even when a condition fails (reject still names the first failure), to score any path.
enum class EdgeMode { Check, Score };

/// Human-readable name of a rejection reason.
const char* to_string(EdgeReject r);

/// Risk evaluation on one map with one parameter set. Keeps scratch memory, so use one
/// instance per thread (copies are cheap).
class RiskModel {
 public:
  /// The largest r_robot or r_exp in map cells (a node circle of 250 cells reads ~200k heights).
  static constexpr double kMaxRadiusCells = 250.0;
  /// Throws ParamError if the parameters are invalid, r_robot is below the map resolution, or a
  /// parameter would size each check beyond reason on this map: r_robot or r_exp over
  /// kMaxRadiusCells cells, smoothing_step under a tenth of a cell.
  /// The map must outlive the model (a temporary map is refused at compile time).
  RiskModel(const ElevationMap& map, const Params& params, const ZoneMask* zones = nullptr);
  RiskModel(ElevationMap&&, const Params&, const ZoneMask* = nullptr) = delete;

  /// Stability g of the circle of radius r_robot centred at p (eq. 1) and its median height.
  NodeEval evaluate_node(Point2 p) const;

  /// Feasibility (conditions i-iii) and risk w (eq. 4) of the straight motion a -> b, where a.z
  /// and b.z are the nodes' heights. The ellipse has foci a, b and semi-minor axis r_robot.
  EdgeEval evaluate_edge(const Point3& a, const Point3& b, EdgeMode mode = EdgeMode::Check) const;

  const ElevationMap& map() const { return *map_; }
  const Params& params() const { return params_; }
  /// The zones the model honours (nullptr: none); they must outlive the model.
  const ZoneMask* zones() const { return zones_; }

 private:
  const ElevationMap* map_;
  Params params_;
  const ZoneMask* zones_ = nullptr;  // nullptr or empty: no zones
  mutable std::vector<float> scratch_;       // heights of a node circle
  mutable std::vector<float> edge_scratch_;  // points of an edge ellipse (x | y | z)
};

/// Which zone a path segment crosses (outputs: "none", "avoid", "forbidden").
enum class SegmentZone { None, Avoid, Forbidden };
const char* to_string(SegmentZone z);

/// The risk of one path segment as every output reports it (issue 16).
struct SegmentRisk {
  double r_lon = 0.0, r_lat = 0.0, w = 0.0;  ///< eq. 4 over the segment's ellipse (EdgeMode::Score)
  double slope_deg = 0.0;                    ///< inclination of the ground plane under it (asin sqrt(R_lon^2 + R_lat^2)) [deg]; its climb is asin(R_lon)
  double avoid = 0.0;                        ///< the avoid factor by the share of its length inside
  SegmentZone zone = SegmentZone::None;      ///< Forbidden: its ellipse meets a keep-out zone / leaves the allowed area
};

/// Per segment and per point of a path: the segments' risk and each point's stability margin,
/// h_max minus the largest |h - median| in its r_robot circle (NaN where nothing is known).
struct PathRisk {
  std::vector<SegmentRisk> segments;  ///< points.size() - 1 entries (none for fewer than 2 points)
  std::vector<double> node_margin;    ///< points.size() entries [m]
};

/// The risk of the polyline `points` (heights at the points as given) on the model's map and zones.
PathRisk path_risk(const std::vector<Point3>& points, const RiskModel& risk);

}  // namespace trg
