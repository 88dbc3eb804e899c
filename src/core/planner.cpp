// Risk-aware A* on the TRG (paper Sec. III-D, eq. 7).
#include "trg/planner.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>

namespace trg {

const char* to_string(PlanStatus s) {
  switch (s) {
    case PlanStatus::Found: return "found";
    case PlanStatus::NoPath: return "no path";
    case PlanStatus::StartOffMap: return "start off map";
    case PlanStatus::GoalOffMap: return "goal off map";
    case PlanStatus::StartUnknown: return "start on unknown terrain";
    case PlanStatus::GoalUnknown: return "goal on unknown terrain";
    case PlanStatus::StartNotStandable: return "start not standable";
    case PlanStatus::GoalNotStandable: return "goal not standable";
    case PlanStatus::StartNotOnGraph: return "start not on graph";
    case PlanStatus::GoalNotOnGraph: return "goal not on graph";
    case PlanStatus::InvalidRequest: return "invalid request";
  }
  return "?";
}

Planner::Planner(const Graph& graph, const ElevationMap& map, const Params& params)
    : graph_(&graph), risk_(map, params), params_(params) {}

namespace {
double dist3(const Point3& a, const Point3& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}
}  // namespace

Planner::Attach Planner::attach(Point2 q, bool is_start) const {
  Attach out;
  const ElevationMap& map = risk_.map();
  if (!std::isfinite(q.x) || !std::isfinite(q.y)) {
    out.status = PlanStatus::InvalidRequest;
    return out;
  }
  if (!map.contains(q)) {
    out.status = is_start ? PlanStatus::StartOffMap : PlanStatus::GoalOffMap;
    return out;
  }
  const NodeEval ne = risk_.evaluate_node(q);
  if (ne.known_fraction < params_.min_known_fraction) {
    out.status = is_start ? PlanStatus::StartUnknown : PlanStatus::GoalUnknown;
    return out;
  }
  if (!ne.stable) {
    out.status = is_start ? PlanStatus::StartNotStandable : PlanStatus::GoalNotStandable;
    return out;
  }
  out.p = {q.x, q.y, ne.z};
  // candidates: usable nodes within r_exp, nearest first (ties by index)
  std::vector<std::pair<double, int>> cand;
  graph_->for_each_node_within(q, params_.r_exp, [&](int n, double d) {
    if (graph_->node(n).state != NodeState::Invalid) cand.emplace_back(d, n);
  });
  std::sort(cand.begin(), cand.end());
  for (const auto& [dxy, n] : cand) {
    const Point3& pn = graph_->node(n).p;
    if (dxy < 1e-9) {  // on the node itself
      out.node = n;
      out.d = std::abs(pn.z - out.p.z);
      return out;
    }
    const EdgeEval e = is_start ? risk_.evaluate_edge(out.p, pn) : risk_.evaluate_edge(pn, out.p);
    if (e.feasible()) {
      out.node = n;
      out.d = e.d;
      out.w = e.w;
      return out;
    }
  }
  out.status = is_start ? PlanStatus::StartNotOnGraph : PlanStatus::GoalNotOnGraph;
  return out;
}

void Planner::refresh() {
  const Graph& g = *graph_;
  if (revision_ == g.revision()) return;
  const int n = g.node_count();
  first_arc_.assign(static_cast<std::size_t>(n) + 1, 0);
  arcs_.clear();
  arcs_.reserve(2 * static_cast<std::size_t>(g.edge_count()));
  for (int u = 0; u < n; ++u) {
    first_arc_[u] = static_cast<int>(arcs_.size());
    if (g.node(u).state == NodeState::Invalid) continue;
    g.for_each_edge(u, [&](int e, int v) {
      if (g.node(v).state == NodeState::Invalid) return;
      arcs_.push_back({v, g.edge(e).d, g.edge(e).w});
    });
  }
  first_arc_[n] = static_cast<int>(arcs_.size());
  revision_ = g.revision();
}

PlanResult Planner::plan(Point2 start, Point2 goal) { return plan(start, goal, params_.safety_factor); }

PlanResult Planner::plan(Point2 start, Point2 goal, double safety_factor) {
  PlanResult res;
  if (!std::isfinite(safety_factor) || safety_factor < 0.0) {
    res.status = PlanStatus::InvalidRequest;
    res.message = "safety factor Gamma must be a finite number >= 0";
    return res;
  }
  const Attach s = attach(start, true);
  if (s.status != PlanStatus::Found) {
    res.status = s.status;
    res.message = std::string(to_string(s.status)) + " at (" + std::to_string(start.x) + ", " +
                  std::to_string(start.y) + ")";
    return res;
  }
  const Attach t = attach(goal, false);
  if (t.status != PlanStatus::Found) {
    res.status = t.status;
    res.message = std::string(to_string(t.status)) + " at (" + std::to_string(goal.x) + ", " +
                  std::to_string(goal.y) + ")";
    return res;
  }

  refresh();
  const Graph& g = *graph_;
  const std::size_t n = static_cast<std::size_t>(g.node_count());
  if (g_.size() < n) {
    g_.resize(n);
    parent_.resize(n);
    stamp_.resize(n, 0);
    closed_.resize(n);
  }
  if (++generation_ == 0) {  // wrapped: forget every old stamp
    std::fill(stamp_.begin(), stamp_.end(), 0);
    generation_ = 1;
  }
  const double Gamma = safety_factor;
  const auto heuristic = [&](int v) { return dist3(g.node(v).p, t.p); };
  using Entry = std::pair<double, int>;  // (f, node)
  std::vector<Entry> open;
  open.reserve(256);
  const auto touch = [&](int v) {
    if (stamp_[v] != generation_) {
      stamp_[v] = generation_;
      g_[v] = std::numeric_limits<double>::infinity();
      parent_[v] = -1;
      closed_[v] = 0;
    }
  };
  touch(s.node);
  g_[s.node] = s.d * (Gamma * s.w + 1.0);
  open.emplace_back(g_[s.node] + heuristic(s.node), s.node);
  bool reached = false;
  while (!open.empty()) {
    std::pop_heap(open.begin(), open.end(), std::greater<>());
    const int u = open.back().second;
    open.pop_back();
    if (closed_[u]) continue;
    closed_[u] = 1;
    ++res.expanded;
    if (u == t.node) {
      reached = true;
      break;
    }
    const double gu = g_[u];
    for (int k = first_arc_[u], end = first_arc_[u + 1]; k < end; ++k) {
      const Arc& a = arcs_[k];
      const int v = a.to;
      touch(v);
      if (closed_[v]) continue;
      const double gv = gu + a.d * (Gamma * a.w + 1.0);  // eq. 7
      if (gv < g_[v]) {
        g_[v] = gv;
        parent_[v] = u;
        open.emplace_back(gv + heuristic(v), v);
        std::push_heap(open.begin(), open.end(), std::greater<>());
      }
    }
  }
  if (!reached) {
    res.status = PlanStatus::NoPath;
    res.message = "start and goal are not connected on the graph";
    return res;
  }

  // walk back: goal node -> start node
  std::vector<int> chain;
  for (int v = t.node; v >= 0; v = parent_[v]) chain.push_back(v);
  std::reverse(chain.begin(), chain.end());
  Path& path = res.path;
  const auto push = [&](const Point3& p, int id, double w_in) {
    if (!path.points.empty()) path.segment_w.push_back(w_in);
    path.points.push_back(p);
    path.node_ids.push_back(id);
  };
  const bool start_on_node = s.d == 0.0 && dist3(s.p, g.node(s.node).p) < 1e-9;
  const bool goal_on_node = t.d == 0.0 && dist3(t.p, g.node(t.node).p) < 1e-9;
  if (!start_on_node) push(s.p, -1, 0.0);
  for (std::size_t k = 0; k < chain.size(); ++k)
    push(g.node(chain[k]).p, chain[k], k == 0 ? s.w : g.edge(g.find_edge(chain[k - 1], chain[k])).w);
  if (!goal_on_node) push(t.p, -1, t.w);
  if (path.points.size() == 1) push(path.points.front(), path.node_ids.front(), 0.0);
  res.cost = g_[t.node] + t.d * (Gamma * t.w + 1.0);
  res.metrics = path_metrics(path);
  res.metrics.direct_distance = std::hypot(goal.x - start.x, goal.y - start.y);
  res.smoothed = smooth_moving_average(path.points, params_.smoothing_step, params_.smoothing_window);
  res.status = PlanStatus::Found;
  return res;
}

}  // namespace trg
