// trg: risk-aware A* on the Traversal Risk Graph (Sec. III-D, eq. 7).
#pragma once

#include <cstdint>
#include <string>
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

/// Human-readable name of a status.
const char* to_string(PlanStatus s);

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
/// Keeps search buffers between calls; use one instance per thread.
class Planner {
 public:
  /// The graph and map must outlive the planner. Throws ParamError on invalid parameters.
  Planner(const Graph& graph, const ElevationMap& map, const Params& params);
  Planner(Graph&&, const ElevationMap&, const Params&) = delete;
  Planner(const Graph&, ElevationMap&&, const Params&) = delete;

  /// Plans from start to goal [m] with the safety factor of the parameters.
  PlanResult plan(Point2 start, Point2 goal);
  /// Plans from start to goal [m] with safety factor `safety_factor` (Gamma >= 0).
  PlanResult plan(Point2 start, Point2 goal, double safety_factor);

 private:
  struct Attach {
    PlanStatus status = PlanStatus::Found;
    Point3 p;
    int node = -1;
    double d = 0, w = 0;
  };
  Attach attach(Point2 q, bool is_start) const;
  void refresh();  // rebuild the compact adjacency when the graph has changed

  struct Arc {
    int to;
    double d;
    double w;
  };

  const Graph* graph_;
  RiskModel risk_;
  Params params_;
  // compact copy of the usable part of the graph (CSR), rebuilt when graph_->revision() changes
  std::uint64_t revision_ = ~std::uint64_t{0};
  std::vector<int> first_arc_;
  std::vector<Arc> arcs_;
  // search buffers, reused between calls (valid where stamp_ == generation_)
  std::vector<double> g_;
  std::vector<int> parent_;
  std::vector<std::uint32_t> stamp_;
  std::vector<std::uint8_t> closed_;
  std::uint32_t generation_ = 0;
};

}  // namespace trg
