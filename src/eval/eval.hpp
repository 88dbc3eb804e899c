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
/// stand on (eq. 1), resampled otherwise as in the paper; from `seed`. Throws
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

/// The metrics of one run, the same for every method (Sec. IV-B).
struct RunMetrics {
  bool found = false;      ///< S_path
  double length = 0;       ///< L_path of the smoothed path [m]
  double risk = 0;         ///< W: sum of eq. 4 weights over r_exp-long pieces / L_path
  int infeasible_pieces = 0;  ///< pieces that break the edge conditions (eq. 3, i-ii)
  double plan_ms = 0;
};

/// Post-smooths `path` (moving average, Params::smoothing_*) and scores it: the smoothed path is
/// cut into pieces of about r_exp, each scored with the TRG edge risk (eq. 4) so that every
/// method is compared on one scale.
RunMetrics score_path(const RiskModel& risk, const std::vector<Point3>& path, const Params& params);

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
