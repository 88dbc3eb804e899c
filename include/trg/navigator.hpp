// trg: planning with partial knowledge (paper Sec. III-D): sub-goals on frontier nodes while
// the goal is not on the graph, and replanning when the path is invalidated, the sub-goal is
// reached or stops being a frontier, or the goal changes. Core: no I/O, no threads.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "trg/manager.hpp"
#include "trg/planner.hpp"

namespace trg {

/// Why the navigator planned again.
enum class ReplanReason {
  NewGoal,
  PathInvalidated,     ///< a node or edge of the current path became invalid
  SubGoalReached,
  SubGoalNotFrontier,  ///< the sub-goal stopped being a frontier (the terrain beyond is known)
  GoalKnown,           ///< the goal joined the graph while heading to a sub-goal
  NoPath,              ///< the last attempt found nothing; trying again after an update
};
const char* to_string(ReplanReason r);

/// What the navigator is heading for.
struct NavPlan {
  PlanResult plan;            ///< the current path (plan.found() false when there is none)
  bool to_subgoal = false;    ///< the path ends at a frontier node, not at the goal
  int subgoal_node = -1;      ///< that frontier node
  Point2 target;              ///< where the path ends
};

/// Keeps a path to the goal (or to a sub-goal) valid as the graph changes.
class Navigator {
 public:
  /// The manager must outlive the navigator.
  Navigator(const GraphManager& manager, const Params& params);

  /// Sets a new goal [m]; the next step() plans.
  void set_goal(Point2 goal);
  /// Call after every graph update (and whenever a path is wanted): replans if needed and
  /// returns the reason, or nullopt when the current path stands.
  std::optional<ReplanReason> step(Point2 robot);

  const NavPlan& current() const { return current_; }
  std::optional<Point2> goal() const { return goal_; }
  /// True when the robot is within goal_tolerance of the goal.
  bool goal_reached(Point2 robot) const;

 private:
  void replan(Point2 robot);
  /// Plans robot -> target; where the robot's own position fails the start checks, from the
  /// nearest usable node instead.
  PlanResult plan_from(Point2 robot, Point2 target);
  bool path_valid() const;

  const GraphManager* manager_;
  Params params_;
  Planner planner_;
  std::optional<Point2> goal_;
  bool goal_changed_ = false;
  NavPlan current_;
  std::vector<int> exhausted_;  // sub-goals reached that led nowhere
};

}  // namespace trg
