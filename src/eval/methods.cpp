// The TRG-planner and the grid A* baseline behind the Method interface.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <queue>

#include "eval/eval.hpp"
#include "trg/builder.hpp"
#include "trg/planner.hpp"

namespace trg::eval {

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

class TrgMethod final : public Method {
 public:
  TrgMethod(const Params& p, double safety) : params_(p), safety_(safety) { params_.validate(); }
  std::string name() const override {
    char buf[32];
    std::snprintf(buf, sizeof buf, "TRG (Gamma=%g)", safety_);
    return buf;
  }
  double init(const ElevationMap& map, Point2 start_hint) override {
    const auto t0 = Clock::now();
    map_ = &map;
    built_ = GraphBuilder(map, params_).build(start_hint);
    planner_.emplace(built_.graph, map, params_);
    return ms_since(t0);
  }
  MethodResult plan(Point2 start, Point2 goal) override {
    MethodResult out;
    const auto t0 = Clock::now();
    const PlanResult r = planner_->plan(start, goal, safety_);
    out.plan_ms = ms_since(t0);
    out.found = r.found();
    out.note = r.message;
    out.path = r.path.points;
    return out;
  }

 private:
  Params params_;
  double safety_;
  const ElevationMap* map_ = nullptr;
  BuildResult built_;
  std::optional<Planner> planner_;
};

// 8-connected A* on the cells the robot can stand on (eq. 1), cost = horizontal distance.
class GridAStar final : public Method {
 public:
  explicit GridAStar(const Params& p) : params_(p) { params_.validate(); }
  std::string name() const override { return "A*"; }
  double init(const ElevationMap& map, Point2) override {
    const auto t0 = Clock::now();
    map_ = &map;
    const RiskModel risk(map, params_);
    free_.assign(static_cast<std::size_t>(map.rows()) * map.cols(), 0);
    z_.assign(free_.size(), 0.0f);
    for (int r = 0; r < map.rows(); ++r)
      for (int c = 0; c < map.cols(); ++c) {
        const NodeEval ne = risk.evaluate_node(map.center_of({r, c}));
        free_[idx(r, c)] = ne.stable;
        z_[idx(r, c)] = static_cast<float>(ne.z);
      }
    g_.assign(free_.size(), 0.0);
    parent_.assign(free_.size(), -1);
    stamp_.assign(free_.size(), 0);
    return ms_since(t0);
  }
  MethodResult plan(Point2 start, Point2 goal) override {
    MethodResult out;
    const auto t0 = Clock::now();
    const ElevationMap& m = *map_;
    const Cell s = m.cell_of(start), t = m.cell_of(goal);
    if (!m.contains(s) || !m.contains(t) || !free_[idx(s.row, s.col)] || !free_[idx(t.row, t.col)]) {
      out.note = "start or goal cell is not free";
      out.plan_ms = ms_since(t0);
      return out;
    }
    ++gen_;
    const double res = m.resolution(), diag = res * std::sqrt(2.0);
    const auto h = [&](int r, int c) {  // octile distance: admissible on the 8-connected grid
      const double dr = std::abs(r - t.row), dc = std::abs(c - t.col);
      return res * (std::max(dr, dc) - std::min(dr, dc)) + diag * std::min(dr, dc);
    };
    using Entry = std::pair<double, long>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
    const long si = idx(s.row, s.col), ti = idx(t.row, t.col);
    visit(si, 0.0, -1);
    open.emplace(h(s.row, s.col), si);
    static constexpr int dr8[] = {-1, -1, -1, 0, 0, 1, 1, 1}, dc8[] = {-1, 0, 1, -1, 1, -1, 0, 1};
    bool reached = false;
    while (!open.empty()) {
      const auto [f, u] = open.top();
      open.pop();
      const int ur = static_cast<int>(u / m.cols()), uc = static_cast<int>(u % m.cols());
      if (f > g_[u] + h(ur, uc) + 1e-9) continue;  // stale entry
      if (u == ti) {
        reached = true;
        break;
      }
      for (int k = 0; k < 8; ++k) {
        const int vr = ur + dr8[k], vc = uc + dc8[k];
        if (vr < 0 || vc < 0 || vr >= m.rows() || vc >= m.cols()) continue;
        const long v = idx(vr, vc);
        if (!free_[v]) continue;
        const double gv = g_[u] + ((dr8[k] != 0 && dc8[k] != 0) ? diag : res);
        if (stamp_[v] != gen_ || gv < g_[v]) {
          visit(v, gv, u);
          open.emplace(gv + h(vr, vc), v);
        }
      }
    }
    if (reached) {
      std::vector<long> cells;
      for (long v = ti; v >= 0; v = parent_[v]) cells.push_back(v);
      std::reverse(cells.begin(), cells.end());
      for (long v : cells) {
        const Point2 p = m.center_of({static_cast<int>(v / m.cols()), static_cast<int>(v % m.cols())});
        out.path.push_back({p.x, p.y, z_[v]});
      }
      out.path.front() = {start.x, start.y, z_[si]};
      out.path.back() = {goal.x, goal.y, z_[ti]};
      out.found = true;
    } else {
      out.note = "no free cell path";
    }
    out.plan_ms = ms_since(t0);
    return out;
  }

 private:
  long idx(int r, int c) const { return static_cast<long>(r) * map_->cols() + c; }
  void visit(long v, double g, long parent) {
    stamp_[v] = gen_;
    g_[v] = g;
    parent_[v] = parent;
  }

  Params params_;
  const ElevationMap* map_ = nullptr;
  std::vector<std::uint8_t> free_;
  std::vector<float> z_;
  std::vector<double> g_;
  std::vector<long> parent_;
  std::vector<std::uint32_t> stamp_;
  std::uint32_t gen_ = 0;
};
}  // namespace

std::unique_ptr<Method> make_trg(const Params& params, double safety_factor) {
  return std::make_unique<TrgMethod>(params, safety_factor);
}

std::unique_ptr<Method> make_grid_astar(const Params& params) { return std::make_unique<GridAStar>(params); }

}  // namespace trg::eval
