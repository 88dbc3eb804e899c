// trg closed-loop simulation (issue 3): a robot that sees the true terrain through a local
// sensor window, keeps its Traversal Risk Graph with GraphManager (Sec. III-C), plans with
// Navigator (Sec. III-D) and follows the smoothed path by pure pursuit.
//
// Not part of the core, but like it: no files, no threads, no randomness of its own. The same
// inputs give the same trajectory; only the measured update and planning times differ.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "trg/manager.hpp"
#include "trg/navigator.hpp"
#include "trg/zones.hpp"
#include "trg/params.hpp"
#include "trg/terrain.hpp"

namespace trg::sim {

/// How the simulated robot senses and moves. Times in seconds, lengths in metres, angles in
/// radians (azimuth 0 = east, counter-clockwise).
struct SimOptions {
  Point2 start;
  double start_heading = 0.0;
  Point2 goal;
  /// Half-width of the square sensor window around the robot (radius of the disc when
  /// circular_sensor).
  double sensor_radius = 5.0;
  bool circular_sensor = false;
  /// Forward speed [m/s]; one step (speed * dt) must stay within the lookahead.
  double speed = 0.5;
  /// Pure-pursuit lookahead along the path [m].
  double lookahead = 1.0;
  /// The pursuit point is pulled back along the path until the straight line to it from the
  /// closest point of the path passes within max_cut [m] of every path point it skips, so that
  /// the robot cuts corners (round the end of a wall) by little more than that. 0: plain pure
  /// pursuit.
  double max_cut = 0.05;
  /// Largest turn rate [rad/s] (unicycle).
  double max_turn_rate = 1.5;
  /// Simulation step [s].
  double dt = 0.1;
  /// Period of the graph updates from the sensor window [s] (5 Hz).
  double update_period = 0.2;
  /// Period of the navigator steps (replanning checks) [s] (10 Hz).
  double plan_period = 0.1;
  /// The run ends with "time_limit" after this much simulated time [s].
  double time_limit = 600.0;
  /// The run ends with "no_path" after this long without a path [s].
  double no_path_timeout = 5.0;
  /// The run ends with "stuck" when the robot has not moved more than stuck_distance [m] in
  /// stuck_timeout [s].
  double stuck_timeout = 10.0;
  double stuck_distance = 0.05;

  /// Keep-out zones, allowed areas and avoid zones (issue 16) on the map's grid, and when they
  /// come into force: zones_at = 0 from the start; later, at that simulated time
  /// (GraphManager::set_zones; the navigator replans when they cut its path).
  ZoneMask zones;
  double zones_at = 0.0;

  /// Throws std::invalid_argument naming the first field that is out of range.
  void validate() const;
};

/// The cells of `truth` whose centres lie within the square of half-width `radius` around
/// `robot` (within the disc of that radius when `circular`; the other cells of its bounding box
/// are NaN), as a map on truth's grid: same resolution, origin on truth's cell boundaries.
/// Clipped to the map (any finite radius: one beyond the map sees all of it); an empty map when
/// nothing of it is in range. Throws
/// std::invalid_argument on a radius that is not positive and finite.
ElevationMap sensor_window(const ElevationMap& truth, Point2 robot, double radius, bool circular = false);

/// Raises every known cell whose centre lies within thickness / 2 of the segment a-b by
/// `height` [m] (added to the terrain's height). Returns the number of cells raised.
int add_wall(ElevationMap& map, Point2 a, Point2 b, double height, double thickness = 0.3);

/// How a run ended (None while it runs).
enum class SimOutcome { None, GoalReached, NoPath, TimeLimit, Stuck };
/// The outcome's one name in every output: "goal_reached", "no_path", "time_limit", "stuck" ("" for None).
const char* to_string(SimOutcome o);

/// What kind of thing happened: a replan, a sub-goal chosen, the prior map's graph built, or the end.
enum class SimEventKind { Replan, Subgoal, Build, GoalReached, NoPath, TimeLimit, Stuck, Zones };
/// "replan", "subgoal", "build", "goal_reached", "no_path", "time_limit", "stuck" or "zones"
/// (the zones came into force).
const char* to_string(SimEventKind k);

/// Something that happened during a run.
struct SimEvent {
  double t = 0.0;
  SimEventKind kind = SimEventKind::Replan;
  /// replan: to_string(reason); subgoal: "node N"; otherwise a short explanation.
  std::string detail;
  Point2 where;  ///< the robot's position
  std::optional<ReplanReason> reason;  ///< replan events
  int node = -1;                       ///< subgoal events: the chosen frontier node
  bool was_frontier = false;           ///< subgoal events: that node was a frontier when chosen
};

/// The state at one simulation step (before the robot moves in that step).
struct SimSample {
  double t = 0.0;
  Point3 pose;  ///< x, y and the true map's height there
  double heading = 0.0;
  int nodes = 0;
  int edges = 0;  ///< live edges
  int frontier = 0;
  double update_ms = 0.0;  ///< time of the graph update in this step (0 when none ran)
  double plan_ms = 0.0;    ///< time of the navigator step in this step (0 when none ran)
  bool has_path = false;   ///< the navigator had a path after this step's planning
};

/// Summary of the measured times [ms] (not deterministic).
struct SimTiming {
  int updates = 0;
  double update_ms_mean = 0.0, update_ms_max = 0.0;
  int plans = 0;
  double plan_ms_mean = 0.0, plan_ms_max = 0.0;
};

/// What a run did.
struct SimResult {
  bool reached = false;
  SimOutcome outcome = SimOutcome::None;
  double duration = 0.0;         ///< simulated time at the end [s]
  double distance_driven = 0.0;  ///< 2D length of the driven trajectory [m]
  int replans = 0;               ///< number of replan events
  std::vector<SimSample> trajectory;
  std::vector<Point3> driven;  ///< the poses of the trajectory
  std::vector<SimEvent> events;
  NavPlan last_plan;  ///< the navigator's plan at the end (may have no path)
  /// The last path that was found (smoothed), even when the final plan has none.
  std::vector<Point3> last_path;
  SimTiming timing;
};

/// What the frame callback sees.
struct SimFrame {
  double t;
  const GraphManager& manager;
  Point2 robot;
  double heading;
  const NavPlan& plan;
  const std::vector<Point3>& driven;
  bool last_frame;  ///< the last frame of the run
};

/// One closed-loop run: sensor window on the true map -> GraphManager::update (update_period)
/// -> Navigator::step (plan_period) -> pure pursuit on the smoothed path (dt).
class Simulator {
 public:
  /// `truth` is what the sensor sees (it must outlive the simulator); `prior` what the robot
  /// knows at the start (all NaN for nothing; it must have truth's geometry). Throws
  /// std::invalid_argument on bad options or geometry, ParamError on bad parameters.
  Simulator(const ElevationMap& truth, ElevationMap prior, const Params& params, const SimOptions& options);
  Simulator(ElevationMap&&, ElevationMap, const Params&, const SimOptions&) = delete;
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// Runs until the goal is reached, there is no path, the robot is stuck or time runs out.
  /// `on_frame` (when set) is called at t = 0, every `frame_period` [s] of simulated time, and
  /// once more at the end. Call once.
  SimResult run(const std::function<void(const SimFrame&)>& on_frame = {}, double frame_period = 1.0);

  /// The graph and known terrain (during and after the run).
  const GraphManager& manager() const { return manager_; }
  const Navigator& navigator() const { return navigator_; }
  const SimOptions& options() const { return options_; }

 private:
  const ElevationMap* truth_;
  SimOptions options_;
  Params params_;
  GraphManager manager_;
  Navigator navigator_;
  bool ran_ = false;
};

/// Pure-pursuit tracker of a polyline (exposed for tests).
class PurePursuit {
 public:
  explicit PurePursuit(double lookahead, double max_cut = 0.0) : lookahead_(lookahead), max_cut_(max_cut) {}
  /// Starts following a new path.
  void reset() { index_ = 0; }
  /// The point to steer to: from the point of the path closest to `robot` (searching forward
  /// of the last one, at most `lookahead` + 3 m ahead; where the path passes the robot more
  /// than once within 0.1 m of that distance, the last passage), the first path point at least
  /// `lookahead` further along the path, else the path's last point; then, when max_cut > 0,
  /// pulled back to the farthest point before it (at least the next one) such that the line
  /// from the closest point to it stays within max_cut of the path points in between. Nullopt
  /// for an empty path.
  std::optional<Point2> target(const std::vector<Point3>& path, Point2 robot);
  /// True when the target is the path's last point.
  bool at_end() const { return at_end_; }

 private:
  double lookahead_;
  double max_cut_;
  std::vector<std::pair<double, double>> near_;  // per searched segment: distance, offset of the closest point
  std::size_t index_ = 0;  // segment of the last closest point
  bool at_end_ = false;
};

}  // namespace trg::sim
