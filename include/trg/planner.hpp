// trg: risk-aware A* on the Traversal Risk Graph (Sec. III-D, eq. 7).
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "trg/graph.hpp"
#include "trg/params.hpp"
#include "trg/path.hpp"
#include "trg/risk.hpp"
#include "trg/terrain.hpp"

namespace trg {

/// Outcome of a planning request. Anything but Found leaves the path empty.
enum class PlanStatus {
  Found,
  NoPath,             ///< start and goal are on the graph but not connected
  StartOffMap,
  GoalOffMap,
  StartUnknown,       ///< too little terrain known around the start
  GoalUnknown,
  StartNotStandable,  ///< eq. 1 fails at the start
  GoalNotStandable,
  StartNotOnGraph,    ///< no valid node within r_exp joins the start by a feasible edge
  GoalNotOnGraph,
  InvalidRequest,     ///< non-finite coordinates or a negative safety factor
};

/// The status's one name, the same in every output (CLI JSON, HTTP, Python, ROS): "found",
/// "no_path", "goal_off_map", ...
const char* to_string(PlanStatus s);
/// The status in words, for messages: "goal off map", "start not on graph", ...
const char* describe(PlanStatus s);

/// The answer to a planning request.
struct PlanResult {
  PlanStatus status = PlanStatus::NoPath;
  std::string message;              ///< one line explaining a status other than Found
  Path path;                        ///< start, graph nodes, goal
  std::vector<Point3> smoothed;     ///< moving-average smoothed path
  PathMetrics metrics;              ///< of `path`
  double cost = 0.0;                ///< eq. 7 cost of `path`
  int expanded = 0;                 ///< nodes taken from the A* open list
  bool found() const { return status == PlanStatus::Found; }
};

/// A* search with cost C(v_{i+1}) = C(v_i) + d (Gamma w + 1) and the Euclidean heuristic.
///
/// One planner may be shared by any number of threads: plan() is const and thread-safe. The
/// search runs on an immutable compact copy of the graph (rebuilt once when the graph's
/// revision changes; queries already running keep the copy they started on), and every query
/// takes its own search state (g-values, parents, open list) from a pool, so plans on one graph
/// run in parallel. The graph itself must not change while a plan runs (the caller's lock, as
/// in service::PlanningService).
class Planner {
 public:
  /// The graph and map must outlive the planner. Throws ParamError on invalid parameters.
  Planner(const Graph& graph, const ElevationMap& map, const Params& params);
  Planner(Graph&&, const ElevationMap&, const Params&) = delete;
  Planner(const Graph&, ElevationMap&&, const Params&) = delete;
  ~Planner();
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  /// Plans from start to goal [m] with the safety factor of the parameters.
  PlanResult plan(Point2 start, Point2 goal) const;
  /// Plans from start to goal [m] with safety factor `safety_factor` (Gamma >= 0).
  PlanResult plan(Point2 start, Point2 goal, double safety_factor) const;

 private:
  struct SearchGraph;  // the compact graph of one revision (planner.cpp)
  struct Search;       // one query's state (planner.cpp)
  struct Attach {
    PlanStatus status = PlanStatus::Found;
    Point3 p;
    int node = -1;  ///< graph node index
    double d = 0, w = 0;
  };
  Attach attach(Search& q, Point2 p, bool is_start) const;
  /// The compact graph of the graph's current revision, built if needed.
  std::shared_ptr<const SearchGraph> search_graph() const;
  std::unique_ptr<Search> take_search() const;
  void give_back(std::unique_ptr<Search> q) const;

  const Graph* graph_;
  const ElevationMap* map_;
  Params params_;
  mutable std::mutex mutex_;  // guards graph_copy_ and idle_
  mutable std::shared_ptr<const SearchGraph> graph_copy_;
  mutable std::vector<std::unique_ptr<Search>> idle_;  // search states not in use
};

}  // namespace trg
