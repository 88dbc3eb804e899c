// trg: risk-aware A* on the Traversal Risk Graph (Sec. III-D, eq. 7).
#pragma once

#include <cstdint>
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
    int node = -1;  ///< graph node index
    double d = 0, w = 0;
  };
  Attach attach(Point2 q, bool is_start);
  void refresh();  // rebuild the compact graph when the graph has changed

  // The search runs on a compact copy of the usable part of the graph (CSR), rebuilt by
  // refresh() when graph_->revision() changes. Its nodes ("slots") are the graph's non-Invalid
  // nodes renumbered along a Hilbert curve over their positions, so that nodes near each other
  // on the terrain are near each other in memory.
  struct Place {  // per slot; read when the heuristic of the slot is needed
    double x, y, z;
    int node;  ///< graph node index
  };
  struct State {  // per slot; g and parent_arc are valid where (tag >> 1) == generation_
    double g;           ///< best cost so far, -inf once closed
    std::uint32_t tag;  ///< generation_ << 1, bit 0 set once closed
    int parent_arc;     ///< arc by which the slot was reached (-1 at the start)
  };
  struct ArcData {
    double d;  ///< edge length [m]
    double w;  ///< edge risk weight
  };
  // Open list entry, ordered by (f, graph node index): ties resolve as with the graph's own
  // numbering, whatever the slot order. f_bits is f mapped to an integer of the same order.
  struct OpenEntry {
    std::uint64_t f_bits;
    std::uint32_t node;  ///< graph node index
    std::uint32_t slot;
  };
  static bool comes_first(const OpenEntry& a, const OpenEntry& b) {
    return (a.f_bits < b.f_bits) | ((a.f_bits == b.f_bits) & (a.node < b.node));
  }
  // fills the open list past its end; comes after every real entry
  static constexpr OpenEntry kSentinel{~std::uint64_t{0}, ~std::uint32_t{0}, 0};

  const Graph* graph_;
  RiskModel risk_;
  Params params_;
  std::uint64_t revision_ = ~std::uint64_t{0};
  std::vector<int> slot_of_;    // graph node -> slot, -1 for Invalid nodes
  std::vector<Place> place_;    // slot -> position and graph node
  std::vector<int> first_arc_;  // slot -> its first arc, size slots + 1
  std::vector<int> arc_to_;     // arc -> head slot
  std::vector<ArcData> arc_data_;
  // arc -> its eq. 7 cost d (Gamma w + 1) for Gamma = cost_gamma_, computed when the tail slot
  // is first expanded with that Gamma (then cost_stamp_[tail] == cost_generation_)
  std::vector<double> arc_cost_;
  std::vector<std::uint32_t> cost_stamp_;
  std::uint32_t cost_generation_ = 0;  // 0: no costs yet
  double cost_gamma_ = 0;
  // search buffers, reused between calls
  std::vector<State> state_;
  std::vector<OpenEntry> open_;  // indexed 4-ary min-heap, padded with sentinels
  std::vector<int> heap_pos_;    // slot -> its index in open_ while open
  std::uint32_t generation_ = 0;
  std::vector<std::pair<double, int>> candidates_;  // attach() scratch
  std::vector<int> chain_;                          // path reconstruction scratch
};

}  // namespace trg
