// Planning with partial knowledge: sub-goals and replanning (paper Sec. III-D).
#include "trg/navigator.hpp"

#include <algorithm>
#include <cmath>

namespace trg {

const char* to_string(ReplanReason r) {
  switch (r) {
    case ReplanReason::NewGoal: return "new goal";
    case ReplanReason::PathInvalidated: return "path invalidated";
    case ReplanReason::SubGoalReached: return "sub-goal reached";
    case ReplanReason::SubGoalNotFrontier: return "sub-goal no longer a frontier";
    case ReplanReason::GoalKnown: return "goal on the graph";
    case ReplanReason::NoPath: return "no path yet";
  }
  return "?";
}

namespace {
// How many frontier nodes, nearest to the goal first, a sub-goal search tries.
constexpr int kSubGoalCandidates = 16;

bool start_failed(PlanStatus s) {
  return s == PlanStatus::StartNotStandable || s == PlanStatus::StartNotOnGraph || s == PlanStatus::StartUnknown;
}

bool goal_missing(PlanStatus s) {
  // the goal is not on the graph yet, or not connected to the robot yet: explore towards it
  return s == PlanStatus::GoalUnknown || s == PlanStatus::GoalNotOnGraph || s == PlanStatus::NoPath;
}
}  // namespace

Navigator::Navigator(const GraphManager& manager, const Params& params)
    : manager_(&manager), params_(params), planner_(manager.graph(), manager.map(), params, &manager.zones()) {}

void Navigator::set_goal(Point2 goal) {
  goal_ = goal;
  goal_changed_ = true;
  exhausted_.clear();
}

bool Navigator::goal_reached(Point2 robot) const {
  return goal_ && std::hypot(robot.x - goal_->x, robot.y - goal_->y) < params_.goal_tolerance;
}

bool Navigator::path_valid() const {
  const Graph& g = manager_->graph();
  const std::vector<int>& ids = current_.plan.path.node_ids;
  int prev = -1;
  for (int id : ids) {
    if (id < 0) continue;
    if (id >= g.node_count() || g.node(id).state == NodeState::Invalid) return false;
    if (prev >= 0 && !g.has_edge(prev, id)) return false;
    prev = id;
  }
  return true;
}

std::optional<ReplanReason> Navigator::step(Point2 robot) {
  if (!goal_) return std::nullopt;
  std::optional<ReplanReason> why;
  if (goal_changed_) {
    why = ReplanReason::NewGoal;
  } else if (!current_.plan.found()) {
    why = ReplanReason::NoPath;
  } else if (!path_valid()) {
    why = ReplanReason::PathInvalidated;
  } else if (current_.to_subgoal) {
    const Point3& sp = manager_->graph().node(current_.subgoal_node).p;
    if (plan_from(robot, *goal_).found()) {
      why = ReplanReason::GoalKnown;
    } else if (std::hypot(robot.x - sp.x, robot.y - sp.y) < params_.subgoal_tolerance) {
      why = ReplanReason::SubGoalReached;
      exhausted_.push_back(current_.subgoal_node);
    } else if (manager_->graph().node(current_.subgoal_node).state != NodeState::Frontier) {
      why = ReplanReason::SubGoalNotFrontier;
    }
  }
  if (why) replan(robot);
  goal_changed_ = false;
  return why;
}

PlanResult Navigator::plan_from(Point2 robot, Point2 target) {
  PlanResult r = planner_.plan(robot, target);
  if (!start_failed(r.status)) return r;
  // The robot drives along edges, which eq. 3-4 check as a whole, not point by point, so it can
  // stand where a node circle would fail eq. 1. Plan from the nearest usable nodes instead; the
  // path then starts there and the robot's controller joins it.
  const Graph& g = manager_->graph();
  std::vector<std::pair<double, int>> near;
  g.for_each_node_within(robot, params_.r_exp + params_.r_robot, [&](int n, double d) {
    if (g.node(n).state != NodeState::Invalid) near.emplace_back(d, n);
  });
  std::sort(near.begin(), near.end());
  for (const auto& [d, n] : near) {
    PlanResult from_node = planner_.plan({g.node(n).p.x, g.node(n).p.y}, target);
    if (!start_failed(from_node.status)) return from_node;
  }
  return r;
}

void Navigator::replan(Point2 robot) {
  NavPlan next;
  next.target = *goal_;
  next.plan = plan_from(robot, *goal_);
  if (!next.plan.found() && goal_missing(next.plan.status)) {
    // sub-goal: the frontier node closest to the goal that the robot can reach
    const Graph& g = manager_->graph();
    std::vector<std::pair<double, int>> cand;
    for (int f : manager_->frontier_nodes()) {
      if (std::find(exhausted_.begin(), exhausted_.end(), f) != exhausted_.end()) continue;
      const Point3& p = g.node(f).p;
      cand.emplace_back(std::hypot(p.x - goal_->x, p.y - goal_->y), f);
    }
    std::sort(cand.begin(), cand.end());
    if (cand.size() > kSubGoalCandidates) cand.resize(kSubGoalCandidates);
    for (const auto& [d, f] : cand) {
      const Point3& p = g.node(f).p;
      PlanResult r = plan_from(robot, {p.x, p.y});
      if (!r.found()) continue;
      next.plan = std::move(r);
      next.to_subgoal = true;
      next.subgoal_node = f;
      next.target = {p.x, p.y};
      break;
    }
  }
  current_ = std::move(next);
}

}  // namespace trg
