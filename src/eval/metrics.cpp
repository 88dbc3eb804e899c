// Metrics computed the same way for every method (Sec. IV-B), and the harness.
#include <chrono>
#include <cmath>

#include "eval/eval.hpp"

namespace trg::eval {

namespace {
double dist3(const Point3& a, const Point3& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
}
}  // namespace

RunMetrics score_path(const RiskModel& risk, const std::vector<Point3>& path, const Params& params) {
  RunMetrics m;
  if (path.size() < 2) return m;
  m.found = true;
  const std::vector<Point3> smoothed = smooth_moving_average(path, params.smoothing_step, params.smoothing_window);
  m.length = polyline_length(smoothed);
  // pieces of about r_exp along the smoothed path, ends at the terrain's standing height
  const std::vector<Point3> cuts = smooth_moving_average(smoothed, params.r_exp, 1);
  const ElevationMap& map = risk.map();
  const auto ground = [&](const Point3& p) {
    const NodeEval ne = risk.evaluate_node({p.x, p.y});
    const double h = std::isfinite(ne.z) ? ne.z : map.height_at({p.x, p.y});
    return Point3{p.x, p.y, std::isfinite(h) ? h : p.z};
  };
  double risk_sum = 0;
  Point3 prev = ground(cuts.front());
  for (std::size_t k = 1; k < cuts.size(); ++k) {
    const Point3 cur = ground(cuts[k]);
    if (dist3(prev, cur) > 1e-9) {
      const EdgeEval e = risk.evaluate_edge(prev, cur, EdgeMode::Score);
      if (!e.feasible()) ++m.infeasible_pieces;
      if (e.reject != EdgeReject::TooFewPoints) risk_sum += e.w;
    }
    prev = cur;
  }
  m.risk = m.length > 0 ? risk_sum / m.length : 0.0;
  return m;
}

std::vector<RunRecord> run_all(const ElevationMap& map, const Params& params, std::vector<std::unique_ptr<Method>>& methods,
                               const std::vector<Scenario>& scenarios, std::vector<double>* init_ms,
                               const std::function<void(int, int)>& progress) {
  const RiskModel risk(map, params);
  std::vector<RunRecord> out;
  const int total = static_cast<int>(methods.size() * scenarios.size());
  if (init_ms) init_ms->clear();
  for (auto& method : methods) {
    const double t_init = method->init(map, scenarios.empty() ? Point2{} : scenarios.front().start);
    if (init_ms) init_ms->push_back(t_init);
    for (const Scenario& sc : scenarios) {
      const MethodResult r = method->plan(sc.start, sc.goal);
      RunRecord rec;
      rec.scenario = sc;
      rec.method = method->name();
      if (r.found) {
        rec.metrics = score_path(risk, r.path, params);
        rec.smoothed = smooth_moving_average(r.path, params.smoothing_step, params.smoothing_window);
        // travel the smoothed path in the deterministic traversal simulator (S_trav, T)
        const TraverseResult tr = traverse(map, params, rec.smoothed);
        rec.metrics.trav_success = tr.success;
        rec.metrics.trav_T = tr.T;
        rec.metrics.trav_failure = to_string(tr.failure);
      }
      rec.metrics.plan_ms = r.plan_ms;
      out.push_back(std::move(rec));
      if (progress) progress(static_cast<int>(out.size()), total);
    }
  }
  return out;
}

}  // namespace trg::eval
