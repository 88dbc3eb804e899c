// trg: hierarchical graph management (paper Sec. III-C): a global graph, the local node set V_l
// of the current measurement window, frontier nodes (eq. 5), local re-checks, expansion from
// frontiers and integration (eq. 6). Core: no I/O, no threads.
#pragma once

#include <random>
#include <utility>
#include <vector>

#include "trg/builder.hpp"
#include "trg/zones.hpp"
#include "trg/graph.hpp"
#include "trg/params.hpp"
#include "trg/risk.hpp"
#include "trg/terrain.hpp"

namespace trg {

/// Counters of one management step.
struct UpdateStats {
  int local_nodes = 0;       ///< |V_l| before expansion
  int invalidated = 0;       ///< local nodes that turned invalid (eq. 1-2)
  int revalidated = 0;       ///< invalid local nodes that became valid again
  int edges_checked = 0;     ///< local edges re-evaluated (eq. 3-4)
  int edges_removed = 0;
  int edges_added = 0;       ///< between local nodes, not counting expansion
  int nodes_added = 0;       ///< by expansion from frontier nodes
  int frontier = 0;          ///< |V_f| after the step
  bool rooted = false;       ///< the graph was empty and got its first node at the robot
};

/// What recheck_graph changed.
struct RecheckStats {
  int nodes_checked = 0;     ///< nodes that were not Invalid before
  int nodes_dropped = 0;     ///< of them, those that turned Invalid (not stable there, or left without an edge)
  int edges_checked = 0;     ///< live edges between nodes that stayed, re-evaluated
  int edges_dropped = 0;     ///< edges removed: infeasible there, or at a dropped node
  int edges_reweighted = 0;  ///< feasible edges whose d or w changed
};

/// Re-checks a whole graph against `map`, for a graph built on another map (a graph file whose
/// map signature differs from the map it is used on): every node that is not Invalid is
/// re-evaluated (eq. 1) and turns Invalid, losing its edges, when it is not stable there; the
/// others take the median height there; every live edge between them is re-evaluated
/// (conditions i-iii, eq. 3) and removed when infeasible, else given the new d and w (eq. 4);
/// nodes left without an edge turn Invalid (eq. 2). Frontier nodes stay Frontier when they pass.
/// The same checks GraphManager::update makes in its window, over the whole map. Throws
/// ParamError when the parameters do not fit the map (r_robot below its resolution).
/// With `zones` (on the map's grid), nodes and edges they forbid are dropped too and the
/// edges' avoid factors are theirs.
RecheckStats recheck_graph(Graph& graph, const ElevationMap& map, const Params& params, const ZoneMask* zones = nullptr);

/// Keeps the TRG of a robot that sees its terrain through a moving local window.
class GraphManager {
 public:
  /// `known` is the terrain the robot knows at the start: all unknown (NaN) when it has no prior
  /// map, the full map for a prebuilt one. The manager owns it and updates it from measurements.
  /// Throws ParamError on invalid parameters.
  GraphManager(ElevationMap known, const Params& params);
  GraphManager(const GraphManager&) = delete;  // the builder points at map_
  GraphManager& operator=(const GraphManager&) = delete;

  /// Builds the global graph on the known terrain by wavefront from `start` (a prebuilt map).
  /// `progress` as for GraphBuilder::build (it may throw to abandon the build: the graph is
  /// then left as it was).
  BuildStatus build_from(Point2 start, const BuildProgress& progress = {}, const Parallel* parallel = nullptr);

  /// Starts from a prebuilt graph instead (for example one loaded from a graph file) that was
  /// built on this map with these parameters; management then goes on from it.
  void adopt(Graph graph) {
    const std::uint64_t old = graph_.revision();
    graph_ = std::move(graph);
    graph_.advance_revision_past(old);  // planners holding graph() must not reuse their caches
  }

  /// Writes the known cells of a local measurement (same resolution, aligned to this map's grid)
  /// into the known terrain; returns the box it covers, clipped to the map. Throws
  /// std::invalid_argument if resolutions or grids differ.
  Box integrate(const ElevationMap& local);

  /// One management step for the window `window` [m] around the robot at `robot` (Sec. III-C):
  /// re-check the stability of the local non-frontier nodes and the edges between valid local
  /// nodes, wire new feasible edges between them, expand from frontier nodes inside the window,
  /// and mark frontier nodes (eq. 5). Nothing outside the window changes. If the graph is empty
  /// it is rooted at the robot when the robot can stand there.
  UpdateStats update(Point2 robot, const Box& window);

  /// integrate(local) then update(robot, the box local covers).
  UpdateStats update(const ElevationMap& local, Point2 robot);

  /// Sets the keep-out zones, allowed areas and avoid zones (on the map's grid; an empty mask
  /// clears them) and re-checks only the nodes and edges where they changed, through the same
  /// path as an update (nodes turn invalid or valid again, edges are removed, re-weighted or
  /// wired anew between nodes there). Ground that was never sampled because a zone covered it
  /// gets nodes when the graph grows there again (expansion, or a new build).
  UpdateStats set_zones(ZoneMask zones);
  const ZoneMask& zones() const { return zones_; }

  const ElevationMap& map() const { return map_; }
  const Graph& graph() const { return graph_; }
  const Params& params() const { return params_; }
  /// Nodes in state Frontier, ascending.
  std::vector<int> frontier_nodes() const;

 private:
  /// Steps 3-4 of update() on `window`: local nodes re-checked (but `seeds`), edges between them
  /// re-checked or wired, and the ring just outside re-checked.
  void recheck_window(const Box& window, const std::vector<int>& local, const std::vector<int>& seeds, UpdateStats& st);
  bool covered(Point2 u, int self) const;
  /// eq. 5 for node i seen from the robot: valid and its outward point outside the graph.
  bool outward_uncovered(int i, Point2 robot, Point2* outward) const;

  Params params_;
  ElevationMap map_;
  ZoneMask zones_;  // before builder_, whose risk model points at it
  GraphBuilder builder_;
  Graph graph_;
  std::mt19937_64 rng_;
  BuildStats stats_;
};

}  // namespace trg
