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
#include "trg/zones.hpp"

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
  StartInZone,        ///< the robot's circle at the start meets a keep-out zone or leaves the allowed area
  GoalInZone,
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
  double cost = 0.0;                ///< eq. 7 cost of `path` (each segment's times 1 + its avoid factor)
  PathRisk risk;                    ///< per segment R_lon, R_lat, w, slope, zone; per point the stability margin
  int expanded = 0;                 ///< nodes taken from the A* open list
  bool found() const { return status == PlanStatus::Found; }
};

/// What a planner's search graph holds now (Planner::info).
struct PlannerInfo {
  int slots = 0;                  ///< usable graph nodes it holds (and retired ones)
  int pages = 0;                  ///< pages of slots (a change rebuilds only the pages it touches)
  int appended_slots = 0;         ///< slots added by changes since it was last made whole
  std::uint64_t patches = 0;      ///< versions made by patching since it was last made whole
  std::size_t memory_bytes = 0;   ///< heap memory of the search graph
  int landmarks = 0;              ///< ALT landmarks in use (0: none, or out of date)
  int changed_regions = 0;        ///< regions changed since the landmarks were made
  std::size_t landmark_bytes = 0; ///< memory of the landmark table
};

/// A* search with cost C(v_{i+1}) = C(v_i) + d (Gamma w + 1) (1 + avoid) and the Euclidean
/// heuristic (avoid: Edge::avoid, 0 outside avoid zones; the factor is >= 1, so the Euclidean
/// and landmark bounds stay lower bounds).
///
/// One planner may be shared by any number of threads: plan() is const and thread-safe. The
/// search runs on an immutable compact copy of the graph in pages; when the graph changes, the
/// next plan makes the next version from the graph's change journal, rebuilding only the pages
/// the change touched (queries already running keep the version they started on). Every query
/// takes its own search state (g-values, parents, open list, allocated only where the search
/// goes) from a pool, so plans on one graph run in parallel. The graph itself must not change
/// while a plan runs (the caller's lock, as in service::PlanningService).
class Planner {
  struct SearchGraph;  // the compact graph of one revision (planner.cpp)

 public:
  /// The graph and map must outlive the planner. Throws ParamError on invalid parameters.
  /// `zones` (optional; on the map's grid, outliving the planner): the zones the graph was built
  /// or re-checked with; the start and goal are joined to the graph under them (StartInZone,
  /// GoalInZone) and the path's risk (PlanResult::risk) names the zones it crosses. They are
  /// read at each plan (GraphManager::set_zones may change them between plans).
  Planner(const Graph& graph, const ElevationMap& map, const Params& params, const ZoneMask* zones = nullptr);
  Planner(Graph&&, const ElevationMap&, const Params&, const ZoneMask* = nullptr) = delete;
  Planner(const Graph&, ElevationMap&&, const Params&, const ZoneMask* = nullptr) = delete;
  ~Planner();
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  /// Plans from start to goal [m] with the safety factor of the parameters.
  PlanResult plan(Point2 start, Point2 goal) const;
  /// Plans from start to goal [m] with safety factor `safety_factor` (Gamma >= 0).
  PlanResult plan(Point2 start, Point2 goal, double safety_factor) const;

  /// The search graph for the graph as it is now (made or patched if needed).
  PlannerInfo info() const;
  /// Makes the search graph whole again (Hilbert order for every slot, no retired slots): a
  /// planner does it by itself when patches have added many slots; a caller with a spare
  /// thread may do it sooner. The graph must not change meanwhile.
  void compact() const;

  /// Computes ALT lower bounds (landmarks, the triangle inequality: Goldberg and Harrelson,
  /// SODA 2005): `count` landmarks chosen farthest-first, the eq. 7 cost with Gamma =
  /// Params::safety_factor from each to every node. Later plans take h = max(Euclidean, ALT)
  /// (for a smaller Gamma the ALT bound is scaled by (1 + Gamma w_max) / (1 + Gamma_L w_max),
  /// w_max the largest risk weight of the graph: 1 at most for eq. 4), which finds
  /// the same optimal path with fewer expansions. Graph changes made after it keep the bound
  /// admissible and consistent: a region that changed (edges added or cheaper, new nodes) gets
  /// the bound min(ALT, distance to the region + the region's distance to the goal), so the
  /// table stays usable until too many regions changed (then refresh it; needs_landmarks()).
  /// Works on the search graph of the moment without holding any lock of the caller's for
  /// long: the graph may change meanwhile (the table then starts out with those changes as
  /// changed regions). Costs `count` + 1 Dijkstra searches over the whole graph.
  void prepare_landmarks(int count = 8) const;

  /// The search graph of the moment, held: made or patched from the graph during this call
  /// (which must not change meanwhile), usable after it while the graph changes.
  class Snapshot {
   public:
    Snapshot() = default;

   private:
    friend class Planner;
    std::shared_ptr<const SearchGraph> graph_;
    const Planner* owner_ = nullptr;
  };
  Snapshot snapshot() const;
  /// prepare_landmarks() on a snapshot: the long part needs no lock of the caller's, only the
  /// snapshot() call does. The snapshot must come from this planner's snapshot() (throws
  /// std::invalid_argument otherwise: another planner's may be of a revision this one has not
  /// seen, whose changes the landmarks would then not count as changed regions).
  void prepare_landmarks(const Snapshot& snapshot, int count) const;
  /// True when landmarks were prepared and are now out of date or too weak (many changed
  /// regions): a caller with a spare thread calls prepare_landmarks() again.
  bool needs_landmarks() const;

 private:
  struct Search;       // one query's state (planner.cpp)
  struct Landmarks;    // ALT table (planner.cpp)
  struct Attach {
    PlanStatus status = PlanStatus::Found;
    Point3 p;
    int node = -1;  ///< graph node index
    double d = 0, w = 0, avoid = 0;
    bool footprint_off_map = false;  ///< off map because the robot's circle leaves the map
  };
  Attach attach(Search& q, Point2 p, bool is_start) const;
  /// What the zones add to the message of status `s` for point p ("" without zones).
  std::string zone_note(PlanStatus s, Point2 p) const;
  /// The compact graph of the graph's current revision, built if needed.
  std::shared_ptr<const SearchGraph> search_graph() const;
  /// Before `next` (a whole copy, new slot numbers) replaces graph_copy_: the landmarks
  /// follow it (remapped), or are dropped when out of date. Holds mutex_.
  void carry_landmarks(const SearchGraph& next) const;
  std::unique_ptr<Search> take_search() const;
  void give_back(std::unique_ptr<Search> q) const;

  const Graph* graph_;
  const ElevationMap* map_;
  Params params_;
  const ZoneMask* zones_ = nullptr;
  mutable std::mutex mutex_;  // guards graph_copy_, idle_, landmarks_ and the change log
  mutable std::shared_ptr<const SearchGraph> graph_copy_;
  mutable std::vector<std::unique_ptr<Search>> idle_;  // search states not in use
  mutable std::shared_ptr<const Landmarks> landmarks_;
  mutable bool landmarks_wanted_ = false;  // prepare_landmarks() was called
  // regions of the graph changes since change_log_start_ (revision of the version they led to,
  // the box of the changed nodes); changes before change_log_start_ are unknown
  mutable std::vector<std::pair<std::uint64_t, Box>> change_log_;
  mutable std::uint64_t change_log_start_ = 0;
};

}  // namespace trg
