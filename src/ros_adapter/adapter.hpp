// trg ROS adapter (issue 7): everything the ROS node does, without ROS. The node
// (apps/ros/trg_planner_node.cpp) only converts messages to the plain types here and publishes
// what the adapter returns, so that a ROS 2 node is a thin file too.
//
// Inputs:  parameters (trg::Params + AdapterOptions), point-cloud maps (N x 3), the robot pose
//          (x, y, yaw) and the goal (x, y), all in one frame (AdapterOptions::frame_id).
// Outputs: the raw and smoothed path with metrics and status (PathOutput), the graph as edge
//          segments with their risk and nodes with their state (GraphMarkers), and the metrics
//          as one JSON line.
//
// When it plans (see docs/ros.md, "Replanning"):
//   - new goal:  set_goal() always plans.
//   - new map:   prebuilt mode (map_is_local = false): every cloud replaces the map, the graph is
//                rebuilt from the robot's pose and the goal is planned again;
//                local mode: every cloud is integrated into the known map, GraphManager::update
//                re-checks the window, then the Navigator decides (path invalidated, sub-goal
//                reached or no longer a frontier, goal on the graph, no path yet).
//   - tick():    (the node calls it periodically, ~replan_period) the Navigator's checks with
//                the current pose, plus "off path": the robot is farther than replan_distance
//                from the current path.
//   - set_pose() only stores the pose (it builds a prebuilt map that was waiting for a pose).
// Single-threaded: the caller serialises calls (roscpp's spin does).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "trg/manager.hpp"
#include "trg/navigator.hpp"
#include "trg/params.hpp"
#include "trg/pointcloud.hpp"
#include "trg/path.hpp"
#include "trg/risk.hpp"
#include "trg/terrain.hpp"
#include "trg/zones.hpp"

namespace trg::ros_adapter {

/// Node-level options (ROS parameters next to the planner's).
struct AdapterOptions {
  /// Frame of maps, poses, goals and outputs.
  std::string frame_id = "map";
  /// Cell size [m] of the elevation maps made from point clouds.
  double map_resolution = 0.1;
  /// Point-cloud -> elevation map (see trg/pointcloud.hpp): points a cell needs (0: from the
  /// cloud's density), ground quantile, holes to fill (cells), how ground points are found
  /// (ROS parameter ~ground: morphological | quantile) and the filter's options (~ground_window,
  /// ~ground_slope, ~ground_threshold, ~ground_max_threshold).
  int min_points = 1;
  double ground_quantile = 0.1;
  int fill_holes = 0;
  io::GroundMethod ground_method = io::GroundMethod::Morphological;
  io::MorphologicalFilterOptions morphological;
  /// These options as PointCloudOptions (resolution = map_resolution): what every cloud, and a
  /// point-cloud map file, is made into a map with.
  io::PointCloudOptions cloud_options() const;
  /// A prebuilt cloud whose map would have more cells than this is refused (one stray point
  /// far away makes a huge, nearly empty map); about 8 bytes per cell while binning.
  double max_map_cells = 2.5e8;
  /// false: each cloud is the whole map (prebuilt, global): rebuild the graph on it.
  /// true: each cloud is a local measurement, integrated into the known map (GraphManager).
  bool map_is_local = false;
  /// Local mode: the extent [m] of the known map. Unset: a square of side local_map_size
  /// centred on the robot's pose when the first cloud arrives.
  std::optional<Box> map_bounds;
  double local_map_size = 100.0;
  /// Replan when the robot is farther than this [m] from the current path (0: never). Must be
  /// 0 or more than r_exp + r_robot (a path may start that far from the robot, at a node).
  double replan_distance = 1.5;

  /// Throws std::invalid_argument naming the first bad field.
  void validate(const Params& params) const;
};

/// Where the adapter stands: waiting for one of its inputs, a failed build, a plan made (its
/// PlanStatus says how it went) or the goal reached.
enum class AdapterState { WaitingForMap, WaitingForPose, WaitingForGoal, BuildFailed, Planned, GoalReached };
/// "waiting_for_map", "waiting_for_pose", "waiting_for_goal", "build_failed", "planned", "goal_reached".
const char* to_string(AdapterState s);

/// The current path and why it is what it is.
struct PathOutput {
  bool found = false;
  AdapterState state = AdapterState::WaitingForMap;
  PlanStatus plan_status = PlanStatus::NoPath;  ///< the planner's outcome (state Planned or GoalReached)
  /// The status word the node publishes: to_string(state), or, for a plan,
  /// trg::to_string(plan_status) ("found", "goal_off_map", ...).
  std::string status() const { return state == AdapterState::Planned ? to_string(plan_status) : to_string(state); }
  std::string message;               ///< one line for people
  std::vector<Point3> raw;           ///< start, graph nodes, goal (or sub-goal)
  std::vector<Point3> smoothed;
  PathMetrics metrics;
  PathRisk risk;                     ///< per raw segment R_lon, R_lat, w, slope, zone; per point the margin
  double cost = 0.0;                 ///< eq. 7 cost of the raw path
  int expanded = 0;                  ///< A* nodes expanded
  bool to_subgoal = false;           ///< the path ends at a frontier node, not at the goal
  Point2 target;                     ///< where the path ends
  std::string reason;                ///< why it was planned last ("new goal", "new map", ...)
  int replans = 0;                   ///< plans made so far
  double plan_ms = 0.0;              ///< time of the last planning step
};

/// One edge for a LINE_LIST marker: its end points and its risk w in [0, 1].
struct EdgeSegment {
  Point3 a, b;
  double w = 0.0;
};
/// One node for a POINTS marker.
struct NodeMarker {
  Point3 p;
  NodeState state = NodeState::Valid;
};
struct GraphMarkers {
  std::vector<EdgeSegment> edges;  ///< one per live edge
  std::vector<NodeMarker> nodes;   ///< every node, all states
};

/// RGB in [0, 1]: white (w = 0) to red (w = 1); w is clamped to [0, 1].
std::array<float, 3> risk_colour(double w);
/// RGB of a node state: valid green, frontier blue, invalid grey.
std::array<float, 3> state_colour(NodeState s);

/// What a call changed, for the node to publish.
struct Update {
  bool path_changed = false;   ///< publish the paths and metrics
  bool graph_changed = false;  ///< publish the graph markers and the traversability grid
  /// Lines for the log, '\n' between them ("" when nothing to say): one for a new map, one
  /// when a graph is built (nodes, edges, time), one per plan (status, length, time).
  std::string note;
};

/// A nav_msgs/OccupancyGrid's content: row 0 is the lowest y (the ElevationMap's row 0 is the
/// highest), origin = the grid's lower-left corner [m] in the planning frame.
struct OccupancyGridData {
  int width = 0, height = 0;  ///< columns, rows
  double resolution = 0.0;    ///< [m per cell]
  double origin_x = 0.0, origin_y = 0.0;
  std::vector<std::int8_t> data;  ///< row-major, width x height
};
/// OccupancyGrid values: a risk w in [0, 1] is round(100 w) capped at 99, so that 100 means only
/// "the robot cannot stand there"; -1 is unknown height or ground the graph has not reached.
constexpr std::int8_t kGridNotStandable = 100;
constexpr std::int8_t kGridUnknown = -1;
/// One value of trg::traversability() (risk in [0, 1], kNotStandable, kNotReached, NaN) as an
/// OccupancyGrid value.
std::int8_t occupancy_value(float traversability);
/// trg::traversability() of `map` (row-major, map rows top down) as an OccupancyGrid (rows
/// bottom up). Throws std::invalid_argument when `values` does not have one value per cell.
OccupancyGridData occupancy_grid(const ElevationMap& map, const std::vector<float>& values);

/// A polygon's ring (x, y [m] in the planning frame; closed or not) as a GeoJSON Polygon, for
/// trg::io::add_zone_geojson in map coordinates. Throws std::invalid_argument for fewer than 3
/// distinct vertices or a coordinate that is not finite.
std::string polygon_geojson(const std::vector<Point2>& ring);

/// A rigid transform (translation + unit quaternion x, y, z, w), for data in another frame.
struct Rigid {
  Point3 t{0.0, 0.0, 0.0};
  double qx = 0.0, qy = 0.0, qz = 0.0, qw = 1.0;
  Point3 apply(const Point3& p) const;
  /// this * other
  Rigid compose(const Rigid& other) const;
};
/// Yaw [rad] of a quaternion (rotation about z of its x axis).
double yaw_of(double qx, double qy, double qz, double qw);

/// Where x, y and z are in a point-cloud buffer (sensor_msgs/PointCloud2 layout).
struct CloudLayout {
  std::uint32_t width = 0, height = 1, point_step = 0, row_step = 0;
  bool big_endian = false;
  /// Byte offsets and sensor_msgs/PointField datatypes (7 = FLOAT32, 8 = FLOAT64).
  std::uint32_t offset[3] = {0, 4, 8};
  std::uint8_t datatype[3] = {7, 7, 7};
};
/// The finite points of a cloud buffer as x0 y0 z0 x1 ... [m], transformed by `tf` when given.
/// Throws std::invalid_argument for an unsupported datatype, fields outside a point, or a
/// buffer shorter than the layout says.
std::vector<double> points_from_cloud(const std::uint8_t* data, std::size_t size, const CloudLayout& layout,
                                      const Rigid* tf = nullptr);

/// A map's known cells as a point-cloud buffer, one point per cell at its centre and height
/// (the layout points_from_cloud reads: x, y, z at offsets 0, 4, 8 as FLOAT32, or 0, 8, 16 as
/// FLOAT64, in the machine's byte order; one row). What trg_publish_cloud publishes.
std::vector<std::uint8_t> cloud_of_map(const ElevationMap& map, bool float64, CloudLayout* layout);

/// The node's logic. See the top of this file for when it plans.
class PlannerAdapter {
 public:
  /// Throws ParamError / std::invalid_argument on bad parameters or options.
  PlannerAdapter(const Params& params, const AdapterOptions& options);
  ~PlannerAdapter();
  PlannerAdapter(const PlannerAdapter&) = delete;
  PlannerAdapter& operator=(const PlannerAdapter&) = delete;

  /// A point-cloud map, n points as x y z rows [m] (non-finite points are skipped). Prebuilt
  /// mode: replaces the map and rebuilds (now if the pose is known, else when it comes); local
  /// mode: integrated into the known map around the robot (dropped until a pose is known).
  /// Throws trg::io::IoError when no elevation map can be made of the points.
  Update set_map(const double* xyz, std::size_t n);
  Update set_map(const std::vector<Point3>& points);
  /// A whole map (prebuilt mode only: std::invalid_argument in local mode, or for a map with no
  /// known height), e.g. a map file the node loaded with trg::io::load_map; `what` names it in
  /// the note. Replaces the map and rebuilds as a point-cloud map does.
  Update set_map(ElevationMap map, const std::string& what);
  /// The robot's pose [m, rad].
  Update set_pose(double x, double y, double yaw);
  /// A new goal [m]: plans.
  Update set_goal(double x, double y);
  /// The periodic replanning check (Navigator::step plus the off-path check).
  Update tick();

  /// How the node's zones (files, polygons) are drawn onto a map's grid: called for every new
  /// map (prebuilt: each map; local: the known map) before its graph is built. What it throws
  /// refuses that map (a zone that cannot be drawn there is not silently left out).
  using ZoneDrawer = std::function<ZoneMask(const ElevationMap&)>;
  void set_zone_drawer(ZoneDrawer draw) { zone_drawer_ = std::move(draw); }
  /// The zones now in force on the current map (a mask on its grid; ZoneMask() clears them):
  /// GraphManager::set_zones re-checks the nodes and edges where they changed, then the goal is
  /// planned again. std::invalid_argument before a map or for a mask on another grid.
  Update set_zones(ZoneMask zones);

  /// The traversability raster (trg::traversability on the graph and the zones) as an
  /// OccupancyGrid; nullopt before a map.
  std::optional<OccupancyGridData> traversability_grid() const;

  const PathOutput& path() const { return path_; }
  GraphMarkers graph_markers() const;
  /// The metrics and status as one JSON object (what the node publishes on path_metrics).
  std::string metrics_json() const;

  bool has_map() const { return manager_ != nullptr; }
  bool has_pose() const { return pose_.has_value(); }
  std::optional<Point2> goal() const { return goal_; }
  /// The graph and known terrain (nullptr before the first map).
  const GraphManager* manager() const { return manager_.get(); }
  const Params& params() const { return params_; }
  const AdapterOptions& options() const { return options_; }

 private:
  Update install_map(ElevationMap map, const std::string& what);
  Update build_pending();
  Update integrate_local(const double* xyz, std::size_t n);
  /// Runs the navigator (forcing a replan when `force` names a reason) and refreshes path_.
  Update navigate(const char* force);
  void set_waiting_status();
  double distance_to_path(Point2 p) const;

  Params params_;
  AdapterOptions options_;
  std::unique_ptr<GraphManager> manager_;
  std::unique_ptr<Navigator> navigator_;
  std::optional<ElevationMap> pending_map_;  // prebuilt map waiting for a pose
  bool built_ = false;                      // prebuilt: the graph was built on the current map
  std::string build_message_;
  std::optional<Point2> pose_;
  double yaw_ = 0.0;
  std::optional<Point2> goal_;
  PathOutput path_;
  ZoneDrawer zone_drawer_;
};

}  // namespace trg::ros_adapter
