// trg: wavefront construction of the Traversal Risk Graph from the robot position (Sec. III-B).
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "trg/graph.hpp"
#include "trg/params.hpp"
#include "trg/risk.hpp"
#include "trg/terrain.hpp"

namespace trg {

/// Outcome of a build.
enum class BuildStatus {
  Ok,
  StartOffMap,        ///< the start lies outside the map
  StartUnknown,       ///< too little of the terrain around the start is known
  StartNotStandable,  ///< the robot cannot stand at the start (eq. 1)
};

/// Human-readable name of a build status.
const char* to_string(BuildStatus s);

/// Counters of one build.
struct BuildStats {
  std::int64_t samples = 0;               ///< positions sampled on r_exp circles
  std::int64_t discarded_off_map = 0;     ///< samples off the map
  std::int64_t discarded_unstable = 0;    ///< case (i): g = 0
  std::int64_t discarded_unreachable = 0; ///< case (i): no feasible edge from the reference node
  std::int64_t merged = 0;                ///< case (ii)
  std::int64_t added = 0;                 ///< case (iii)
  std::int64_t node_checks = 0;           ///< circles evaluated by eq. 1
  std::int64_t edge_checks = 0;           ///< edges evaluated by eq. 3-4
  bool truncated = false;                 ///< stopped at Params::max_nodes
};

/// A built graph with its status.
struct BuildResult {
  BuildStatus status = BuildStatus::Ok;
  Graph graph;
  int root = -1;  ///< node at the start position
  BuildStats stats;
};

/// Called now and then during a build (every 1024 expansions) with the number of nodes so far
/// and the queue length. It may throw to abandon the build; the exception leaves build().
using BuildProgress = std::function<void(int nodes, int queued)>;

/// A way to run work on several threads, given by a caller that has them (the core has no
/// threads of its own): run(n, body) calls body(i, worker) for every i in [0, n), with worker in
/// [0, workers), and returns when all calls are done.
struct Parallel {
  int workers = 1;
  std::function<void(int n, const std::function<void(int i, int worker)>& body)> run;
};

/// Builds a TRG by wavefront sampling from a start position.
///
/// With a Parallel of two or more workers the build evaluates ahead: for a batch of reference
/// nodes at the head of the wavefront queue, the workers compute the stability of their samples
/// and the feasibility and risk of the edges those samples would get against the graph as it
/// is, then one thread runs the wavefront exactly as alone, taking each evaluation from what
/// was computed ahead when its inputs are the same (they are pure functions of the map and the
/// positions) and computing the rest. So the graph is the one-thread graph, node for node and
/// edge for edge, for any number of workers.
class GraphBuilder {
 public:
  /// Throws ParamError if the parameters are invalid for this map.
  /// The map must outlive the builder.
  /// `zones` (optional, on the map's grid) must outlive the builder.
  GraphBuilder(const ElevationMap& map, const Params& params, const ZoneMask* zones = nullptr);
  GraphBuilder(ElevationMap&&, const Params&, const ZoneMask* = nullptr) = delete;

  /// Grows a graph from `start` [m] until the expansion queue is empty. Deterministic for
  /// Params::seed. With `bounds`, samples outside it are discarded, so the graph covers only
  /// that box (a box that holds the whole map gives the whole-map graph).
  BuildResult build(Point2 start, const BuildProgress& progress = {}, const Parallel* parallel = nullptr,
                    const Box* bounds = nullptr) const;

  /// Grows `graph` from the reference nodes in `queue` (the wavefront of Sec. III-B) until the
  /// queue is empty. Samples outside `bounds` (when given) are discarded, so the work stays in
  /// that box. Uses and advances `rng`; adds to `stats`. Returns the nodes it added. Node
  /// states are not touched (new nodes are Valid).
  std::vector<int> expand(Graph& graph, std::vector<int> queue, std::mt19937_64& rng, BuildStats& stats,
                          const Box* bounds = nullptr, const BuildProgress& progress = {},
                          const Parallel* parallel = nullptr) const;

  const RiskModel& risk() const { return risk_; }

 private:
  RiskModel risk_;
};

}  // namespace trg
