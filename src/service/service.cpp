#include "service/service.hpp"

namespace trg::service {

PlanningService::PlanningService(ElevationMap known, const Params& params)
    : params_(params),
      manager_(std::move(known), params),
      navigator_(manager_, params),
      planner_(manager_.graph(), manager_.map(), params) {}

BuildStatus PlanningService::build_from(Point2 start) {
  WriteLock lock(*this);
  return manager_.build_from(start);
}

void PlanningService::adopt(Graph graph) {
  WriteLock lock(*this);
  manager_.adopt(std::move(graph));
}

UpdateStats PlanningService::update(const ElevationMap& local, Point2 robot) {
  WriteLock lock(*this);
  return manager_.update(local, robot);
}

PlanResult PlanningService::plan(Point2 start, Point2 goal, double safety_factor) {
  const auto lock = read_lock();  // the graph does not change while we read it
  return planner_.plan(start, goal, safety_factor);
}

void PlanningService::set_goal(Point2 goal) {
  WriteLock lock(*this);
  navigator_.set_goal(goal);
}

NavPlan PlanningService::navigate(Point2 robot, std::optional<ReplanReason>* why) {
  WriteLock lock(*this);
  const std::optional<ReplanReason> r = navigator_.step(robot);
  if (why) *why = r;
  return navigator_.current();
}

GraphInfo PlanningService::info() const {
  const auto lock = read_lock();
  const Graph& g = manager_.graph();
  GraphInfo out{g.node_count(), g.live_edge_count(), 0, g.revision()};
  for (const Node& n : g.nodes()) out.frontier += n.state == NodeState::Frontier;
  return out;
}

}  // namespace trg::service
