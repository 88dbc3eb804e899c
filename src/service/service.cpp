#include "service/service.hpp"

#include "service/workers.hpp"

#include <chrono>
#include <string>

namespace trg::service {

PlanningService::PlanningService(ElevationMap known, const Params& params)
    : params_(params),
      manager_(std::move(known), params),
      navigator_(manager_, params),
      planner_(manager_.graph(), manager_.map(), params, &manager_.zones()) {}

PlanningService::~PlanningService() {
  {
    std::lock_guard lock(landmarks_mutex_);
    landmarks_stop_ = true;
  }
  landmarks_wake_.notify_all();
  if (landmarks_thread_.joinable()) landmarks_thread_.join();
}

void PlanningService::keep_landmarks(int count) {
  if (count < 1 || count > 64) throw ParamError("landmark count must lie in [1, 64], got " + std::to_string(count));
  std::lock_guard lock(landmarks_mutex_);
  landmarks_count_ = count;
  if (landmarks_thread_.joinable()) return;
  landmarks_thread_ = std::thread([this] {
    for (bool first = true;; first = false) {
      int count = 0;
      {
        std::unique_lock lock(landmarks_mutex_);
        // after the first table: wait until changes have made it weak (checked on every update
        // and at least once a second)
        while (!landmarks_stop_ && !first && !planner_.needs_landmarks())
          landmarks_wake_.wait_for(lock, std::chrono::seconds(1));
        if (landmarks_stop_) return;
        count = landmarks_count_;
      }
      Planner::Snapshot snap;
      {
        const auto read = read_lock();  // the graph holds still while its search graph is taken
        snap = planner_.snapshot();
      }
      planner_.prepare_landmarks(snap, count);
    }
  });
}

PlannerInfo PlanningService::planner_info() const {
  const auto lock = read_lock();
  return planner_.info();
}

BuildStatus PlanningService::build_from(Point2 start, int threads) {
  WorkerPool pool(threads);
  const Parallel parallel = pool.parallel();
  WriteLock lock(*this);
  return manager_.build_from(start, {}, &parallel);
}

void PlanningService::adopt(Graph graph) {
  WriteLock lock(*this);
  manager_.adopt(std::move(graph));
}

UpdateStats PlanningService::update(const ElevationMap& local, Point2 robot) {
  UpdateStats st;
  {
    WriteLock lock(*this);
    st = manager_.update(local, robot);
  }
  landmarks_wake_.notify_all();
  return st;
}

PlanResult PlanningService::plan(Point2 start, Point2 goal, double safety_factor) {
  const auto lock = read_lock();  // the graph does not change while we read it
  return planner_.plan(start, goal, safety_factor);
}

UpdateStats PlanningService::set_zones(ZoneMask zones) {
  UpdateStats st;
  {
    WriteLock lock(*this);
    st = manager_.set_zones(std::move(zones));
  }
  landmarks_wake_.notify_all();
  return st;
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
