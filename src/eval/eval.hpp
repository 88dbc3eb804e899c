// trg evaluation (the paper's Sec. IV-V experiments, issue 4): scenarios, planning methods
// behind one interface (as OMPL's Benchmark treats planners alike), and the metrics computed
// the same way for every method. Not part of the core; no file I/O here either (the CLI
// writes the results).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "trg/params.hpp"
#include "trg/path.hpp"
#include "trg/risk.hpp"
#include "trg/terrain.hpp"

namespace trg::eval {

/// One planning problem. Headings are kept for the record (the paper draws them); the planners
/// here plan positions.
struct Scenario {
  int id = 0;
  std::string sequence;  ///< "Short", "Medium" or "Long"
  double distance = 0;   ///< straight-line start-goal distance [m]
  Point2 start, goal;
  double start_heading = 0, goal_heading = 0;  ///< [rad]
};

/// `count` problems at straight-line distance `distance` [m] whose start and goal the robot can
/// stand on (eq. 1, with its whole footprint on the map), resampled otherwise as in the paper;
/// from `seed`. Throws
/// std::runtime_error if the map has too little standable ground to find them.
std::vector<Scenario> make_scenarios(const ElevationMap& map, const Params& params, const std::string& sequence,
                                     double distance, int count, std::uint64_t seed);
/// Short (10 m), Medium (20 m) and Long (30 m), `count` each, ids numbered through.
std::vector<Scenario> paper_scenarios(const ElevationMap& map, const Params& params, int count, std::uint64_t seed);

/// What a method returns for one problem.
struct MethodResult {
  bool found = false;
  std::vector<Point3> path;  ///< raw waypoints (start ... goal), z from the map
  double plan_ms = 0;        ///< wall-clock planning time
  std::string note;          ///< why not found
};

/// A planning method. init() prepares it for a map (graph build, cost map, ...); plan() may be
/// called many times after it.
class Method {
 public:
  virtual ~Method() = default;
  virtual std::string name() const = 0;
  /// Prepares for `map`; returns the wall-clock time it took [ms]. `start_hint` is a standable
  /// point (the first scenario's start) for methods that grow from one.
  virtual double init(const ElevationMap& map, Point2 start_hint) = 0;
  virtual MethodResult plan(Point2 start, Point2 goal) = 0;
};

/// TRG-planner with safety factor Gamma (eq. 7). Its graph grows from the start hint.
std::unique_ptr<Method> make_trg(const Params& params, double safety_factor);
/// A* on the grid, 8-connected, distance only; a cell is free when the robot can stand there
/// (eq. 1), as a conventional planner sees the terrain.
std::unique_ptr<Method> make_grid_astar(const Params& params);
/// PRM* (OMPL) with as many samples as the TRG has nodes: state validity = standable (eq. 1),
/// motion validity = the edge conditions (eq. 3); nullptr when this build has no OMPL.
std::unique_ptr<Method> make_prm_star(const Params& params, int samples, std::uint64_t seed);

/// T-Hybrid (Liu et al., IROS 2023), after the authors' implementation: a hybrid map of 0.3 m
/// cells (plane fit over 3 x 3 cells; obstacle when too steep or with outliers beyond h_max, else
/// plane and roughness kept), and a Hybrid-A* over (x, y, heading) with 72 headings, forward and
/// reverse arcs, a pose check (footprint off obstacles, pitch/roll on the cell's plane, roughness)
/// and the roughness/pitch/roll cost with their turn and reverse penalties; the heuristic is a
/// 2D grid distance to the goal. Choices and differences: docs/thybrid.md.
std::unique_ptr<Method> make_thybrid(const Params& params);

/// The metrics of one run, the same for every method (Sec. IV-B).
struct RunMetrics {
  bool found = false;      ///< S_path
  double length = 0;       ///< L_path of the smoothed path [m]
  double risk = 0;         ///< W: sum of eq. 4 weights over r_exp-long pieces / L_path
  int infeasible_pieces = 0;  ///< pieces that break the edge conditions (eq. 3, i-ii)
  double plan_ms = 0;
  bool trav_success = false;  ///< the smoothed path was travelled in the traversal simulator (traverse())
  double trav_T = 0;          ///< T of that travel (0 when not travelled)
  std::string trav_failure;   ///< why the travel failed ("" on success or when no path was found)
};

/// Post-smooths `path` (moving average, Params::smoothing_*) and scores it: the smoothed path is
/// cut into pieces of about r_exp, each scored with the TRG edge risk (eq. 4) so that every
/// method is compared on one scale.
RunMetrics score_path(const RiskModel& risk, const std::vector<Point3>& path, const Params& params);

/// The deterministic traversal simulator (our stand-in for the paper's physics simulator; see
/// docs/traversal.md for the model and the reasons for these defaults).
struct TraverseOptions {
  double speed = 0.5;            ///< forward speed [m/s]
  double dt = 0.05;              ///< time step [s]
  double lookahead = 0.6;        ///< pure-pursuit lookahead along the path [m]
  double max_roll = 0.436;       ///< largest body roll the controller holds [rad] (25 deg)
  double max_pitch = 0.524;      ///< largest body pitch the controller holds [rad] (30 deg)
  double body_clearance = 0.15;  ///< minimum height of the body's underside above the feet plane [m]
  double body_height = 0.28;     ///< nominal body (hip) height above the feet plane [m] (recorded, not used)
  double time_factor = 4.0;      ///< give up after time_factor * L_path / speed + 10 s
};

/// Why a travel failed (None: it did not).
enum class TraverseFailure { None, EmptyPath, OffMap, UnknownTerrain, Step, Roll, Pitch, BodyContact, Timeout };
/// The failure's one name in every output: "" for None, else "empty path", "off map",
/// "unknown terrain", "step", "roll", "pitch", "body contact" or "timeout".
const char* to_string(TraverseFailure f);

/// Outcome of one travel.
struct TraverseResult {
  bool success = false;
  TraverseFailure failure = TraverseFailure::None;  ///< None on success
  double travelled = 0;  ///< L_trav: 3D distance the body centre travelled [m]
  double T = 0;          ///< max(0, (L_trav - L_path) / L_trav), L_path the smoothed path's 3D length
  int steps = 0;         ///< time steps simulated
};

/// Walks a quadruped footprint (r_exp long, 2 r_robot wide) along `smoothed_path` with a
/// unicycle pure-pursuit controller on `map` and checks, every step, the feet (known, on the map,
/// no height jump of h_max or more), the body's roll and pitch (plane fitted through the feet)
/// and the body's clearance. Deterministic: the same input gives the same result.
TraverseResult traverse(const ElevationMap& map, const Params& params, const std::vector<Point3>& smoothed_path,
                        const TraverseOptions& o = {});

/// One row of results.
struct RunRecord {
  Scenario scenario;
  std::string method;
  RunMetrics metrics;
  std::vector<Point3> smoothed;
};

/// Runs every method on every scenario; `progress(done, total)` after each run. Returns the
/// records and fills init_ms (per method, in `methods` order).
std::vector<RunRecord> run_all(const ElevationMap& map, const Params& params, std::vector<std::unique_ptr<Method>>& methods,
                               const std::vector<Scenario>& scenarios, std::vector<double>* init_ms = nullptr,
                               const std::function<void(int, int)>& progress = {});

}  // namespace trg::eval
