// trg: can the robot stand here, and if not, why and where is the nearest place it can (issue 15,
// "a command line that keeps its word"). Plain functions over a RiskModel, so that the CLI, the
// Python module and the server explain a refused start or goal the same way. No printing: the
// callers print describe()'s line.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "trg/graph.hpp"
#include "trg/risk.hpp"

namespace trg {

/// The steepest slope an edge may climb, atan(h_max / r_robot) (eq. 3, condition iii) [deg].
double max_slope_deg(const Params& p);

/// Why a robot can or cannot stand at a point, in the order the planner checks (Planner::attach).
enum class StandVerdict {
  Standable,        ///< eq. 1 holds: every known height in the circle is within h_max of the median
  OffMap,           ///< the point itself lies off the map
  FootprintOffMap,  ///< on the map, but the robot's r_robot circle reaches past its edge
  TooUnknown,       ///< less than min_known_fraction of the circle is known
  InZone,           ///< the circle meets a keep-out zone or leaves the allowed area
  TooRough,         ///< a known height in the circle is h_max or more from the median (eq. 1)
};

/// snake_case name of a verdict ("standable", "off_map", "too_rough", ...).
const char* to_string(StandVerdict v);

/// What the robot's footprint (the r_robot circle) finds at a point. The verdict is
/// RiskModel::evaluate_node's; the other numbers say by how much.
struct StandReport {
  StandVerdict verdict = StandVerdict::OffMap;
  Point2 p;
  double z = 0.0;               ///< median height of the circle [m] (NaN when nothing is known)
  double off_map_by = 0.0;      ///< how far the circle reaches past the map's edge [m] (0: wholly on it)
  double point_off_map_by = 0;  ///< how far the point itself lies off the map [m] (0: on it)
  double known_fraction = 0.0;  ///< known cells / cells in the circle
  double spread = 0.0;          ///< largest |h - median| over the circle's known heights [m]
  double slope_deg = 0.0;       ///< slope of the least-squares plane through them [deg] (0 with < 3 heights)
  double off_plane = 0.0;       ///< the heights' largest distance from that plane [m]: small on a slope, big at a step
  Params params;                ///< h_max, r_robot, min_known_fraction the verdict was made with
  bool standable() const { return verdict == StandVerdict::Standable; }
};

/// The report at `p` (the model's map, parameters and zones).
StandReport explain_stand(const RiskModel& risk, Point2 p);

/// One line in robot terms: "off the map by 0.40 m",
/// "the ground under the robot varies by 0.23 m, more than h_max = 0.16 m; slope 31.0 deg, more
/// than the 28.1 deg the robot climbs" (the ground is close to a plane) or "...; a step or rough
/// ground: heights up to 0.25 m off the plane that fits it best", ... ("the robot can stand here"
/// when it can).
std::string describe(const StandReport& r);

/// The nearest point within `radius` [m] of `p` where the robot can stand (explain_stand is
/// Standable), `p` itself when it is. Searched within growing radii (1 m or 20 cells, then four
/// times more, up to `radius`); in each, candidates lie on a square lattice round `p` at the map's
/// resolution, coarser when that would make more than 1e6 candidates or read more than about 2e8
/// height cells in a pass (the work is bounded whatever the radius); nearest first, ties in a
/// fixed order. nullopt when none is.
struct StandablePoint {
  Point2 p;
  double distance = 0.0;  ///< from the point asked about [m]
};
std::optional<StandablePoint> nearest_standable(const RiskModel& risk, Point2 p, double radius);

/// Values of traversability() besides a risk in [0, 1].
constexpr float kNotStandable = -1.0f;  ///< the robot cannot stand there (explain_stand)
constexpr float kNotReached = -2.0f;    ///< it could stand there, but the graph has no node there

/// A traversability raster on the map's grid (row-major, as ElevationMap): per cell the best risk
/// the graph offers there, the lowest w of the live edges of the valid nodes whose r_robot circle
/// holds the cell's centre (a node without live edges counts as 0); where no such node is,
/// kNotStandable or kNotReached by the node check (eq. 1) at the cell's centre; NaN where the height is
/// unknown. Work: the nodes' circles, and one node check per cell no node covers.
std::vector<float> traversability(const RiskModel& risk, const Graph& graph);

}  // namespace trg
