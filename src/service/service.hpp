// trg: a thread-safe planning service around the core (not part of the core, which has no
// threads). One thread feeds local measurements and updates the graph at its rate (the paper's
// robot: 5 Hz); others ask for paths at theirs (10 Hz). Readers never see a half-updated graph:
// an update holds the lock exclusively, a plan holds it shared.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <thread>
#include <vector>

#include "trg/manager.hpp"
#include "trg/navigator.hpp"
#include "trg/planner.hpp"

namespace trg::service {

/// A snapshot of the graph's size, taken under the lock.
struct GraphInfo {
  int nodes = 0;
  int edges = 0;  ///< alive edges
  int frontier = 0;
  std::uint64_t revision = 0;
};

class PlanningService {
 public:
  /// `known` is the terrain known at the start (all NaN for none); see GraphManager.
  PlanningService(ElevationMap known, const Params& params);
  ~PlanningService();
  PlanningService(const PlanningService&) = delete;
  PlanningService& operator=(const PlanningService&) = delete;

  /// Keeps ALT landmarks for the planner (Planner::prepare_landmarks) from a thread of the
  /// service's own: made now, in the background, and again when graph changes have made them
  /// weak. Plans use them as soon as they are ready, with the same paths' costs (only faster).
  /// The long part holds no lock: updates and plans go on meanwhile.
  void keep_landmarks(int count = 8);
  /// The planner's search graph and landmarks now.
  PlannerInfo planner_info() const;

  /// Builds the graph on the known terrain from `start` (prebuilt map) on `threads` threads (0:
  /// one per core; the same graph for any number); exclusive.
  BuildStatus build_from(Point2 start, int threads = 1);
  /// Starts from a prebuilt graph (for example one loaded from a graph file); exclusive.
  void adopt(Graph graph);
  /// Calls f(const GraphManager&) with the graph and the known terrain under the shared lock
  /// (for exports and viewers) and returns what f returns.
  template <class F>
  auto with_manager(F&& f) const {
    const auto lock = read_lock();
    return f(static_cast<const GraphManager&>(manager_));
  }
  /// Integrates a local measurement and runs one management step; exclusive.
  UpdateStats update(const ElevationMap& local, Point2 robot);
  /// Plans start -> goal with safety factor Gamma on the current graph; shared, so several
  /// threads may plan at once (on one planner: each query has its own search state).
  PlanResult plan(Point2 start, Point2 goal, double safety_factor);
  /// Sets the navigation goal; exclusive.
  void set_goal(Point2 goal);
  /// Lets the navigator replan if needed and returns its current path (or sub-goal path);
  /// exclusive (the navigator keeps state).
  NavPlan navigate(Point2 robot, std::optional<ReplanReason>* why = nullptr);
  /// Graph size now.
  GraphInfo info() const;
  /// Puts `zones` (on the map's grid; empty: none) in force through GraphManager::set_zones,
  /// which re-checks only the nodes and edges where they changed; exclusive, as an update.
  /// Plans from then on honour them (the planner reads the manager's zones at each plan).
  UpdateStats set_zones(ZoneMask zones);

 private:
  /// Exclusive access that new readers cannot starve: a writer takes the gate first, so
  /// readers arriving after it wait until it is done (glibc's shared_mutex prefers readers).
  struct WriteLock {
    std::unique_lock<std::mutex> gate;
    std::unique_lock<std::shared_mutex> lock;
    explicit WriteLock(PlanningService& s) : gate(s.gate_), lock(s.graph_mutex_) {}
  };
  std::shared_lock<std::shared_mutex> read_lock() const {
    { std::lock_guard pass(gate_); }  // wait while a writer is queued
    return std::shared_lock<std::shared_mutex>(graph_mutex_);
  }

  Params params_;
  mutable std::mutex gate_;                // writers queue here (see WriteLock)
  mutable std::shared_mutex graph_mutex_;  // guards manager_ and navigator_
  GraphManager manager_;
  Navigator navigator_;
  Planner planner_;  // on manager_'s graph; thread-safe, follows the graph's revision
  // landmark keeper
  std::thread landmarks_thread_;
  std::mutex landmarks_mutex_;
  std::condition_variable landmarks_wake_;
  bool landmarks_stop_ = false;
  int landmarks_count_ = 0;
};

}  // namespace trg::service
