// The T-Hybrid baseline (Liu et al., IROS 2023, arXiv 2303.05304) behind the Method interface:
// a hybrid map (2D cells classified free / traversable-with-care / obstacle from the 2.5D
// elevation) and a pose-aware Hybrid-A*-style search over (x, y, heading) whose poses on or near
// care cells are checked by placing the robot footprint on the elevation. Written from the
// method's description, not from the authors' code; docs/thybrid.md lists every choice.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
#include <queue>
#include <string>
#include <tuple>
#include <vector>

#include "eval/eval.hpp"

namespace trg::eval {

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

/// Every knob of the baseline (docs/thybrid.md says why these values).
struct Options {
  double plan_res = 0.1;           ///< planning cell size [m] (a multiple of the map resolution)
  double window_half = 0.15;       ///< half-width of the slope/roughness window of a cell [m]
  double max_roll = 25 * kDeg;     ///< footprint plane roll limit
  double max_pitch = 30 * kDeg;    ///< footprint plane pitch limit (also the obstacle slope)
  double free_slope = 10 * kDeg;   ///< a free cell is at most this steep ...
  double free_rough = 0.25;        ///< ... deviates less than this x h_max from its plane ...
  double free_step = 0.5;          ///< ... and has no neighbour step of this x h_max or more
  int headings = 16;               ///< heading bins (22.5 deg)
  double step = 0.25;              ///< arc length of a motion primitive [m]
  double w_trav = 1.0;             ///< traversability cost weight (x slope / max slope, per metre)
  double w_turn = 0.05;            ///< turning penalty [m / rad]
  double w_inplace = 0.1;          ///< extra cost of one turn-in-place primitive [m]
  double goal_tol = 0.3;           ///< goal reached within this 2D distance [m], heading free
  long max_expansions = 2'000'000;
};

enum Cls : std::uint8_t { kFree = 0, kCare = 1, kObstacle = 2 };
enum Flag : std::uint8_t { kExempt = 1, kBlocked = 2 };

class THybrid final : public Method {
 public:
  explicit THybrid(const Params& p) : params_(p) { params_.validate(); }
  std::string name() const override { return "T-Hybrid"; }

  double init(const ElevationMap& map, Point2) override {
    const auto t0 = Clock::now();
    map_ = &map;
    risk_.emplace(map, params_);
    classify();
    const std::size_t states = cls_.size() * static_cast<std::size_t>(o_.headings);
    best_.assign(states, -1);
    stamp_.assign(states, 0);
    closed_.assign(states, 0);
    gen_ = 0;
    return ms_since(t0);
  }

  /// nullptr when the robot can stand at (x, y) with heading yaw, else why not.
  const char* check_pose(double x, double y, double yaw) const {
    const ElevationMap& m = *map_;
    const Cell mc = m.cell_of({x, y});
    if (!m.contains(mc)) return "off map";
    const std::size_t ci = cell_index(mc.row / k_, mc.col / k_);
    if (cls_[ci] == kObstacle || (flags_[ci] & kBlocked)) return "obstacle";
    if (flags_[ci] & kExempt) return nullptr;  // only free cells within the footprint's reach
    const double cy = std::cos(yaw), sy = std::sin(yaw);
    const double hl = params_.r_exp / 2, hw = params_.r_robot;
    const auto world = [&](double f, double l) { return Point2{x + f * cy - l * sy, y + f * sy + l * cy}; };
    // feet at the footprint corners, in order round the rectangle
    static constexpr std::array<std::array<int, 2>, 4> sgn{{{1, 1}, {1, -1}, {-1, -1}, {-1, 1}}};
    std::array<double, 4> z{};
    for (int i = 0; i < 4; ++i) {
      const Point2 w = world(sgn[i][0] * hl, sgn[i][1] * hw);
      if (!m.contains(w)) return "off map";
      const double h = m.height_at(w);
      if (!std::isfinite(h)) return "unknown terrain";
      z[i] = h;
    }
    // least-squares plane z = a + b f + c l through the four corners (symmetric: decoupled)
    double a = 0, b = 0, c = 0;
    for (int i = 0; i < 4; ++i) {
      a += z[i] / 4;
      b += z[i] * sgn[i][0] / (4 * hl);
      c += z[i] * sgn[i][1] / (4 * hw);
    }
    if (std::atan(std::abs(c)) > o_.max_roll) return "roll";
    if (std::atan(std::abs(b)) > o_.max_pitch) return "pitch";
    std::array<double, 4> e{};
    for (int i = 0; i < 4; ++i) e[i] = z[i] - (a + b * sgn[i][0] * hl + c * sgn[i][1] * hw);
    for (int i = 0; i < 4; ++i)
      if (std::abs(e[i] - e[(i + 1) % 4]) >= params_.h_max) return "step";
    // the ground under the body: no obstacle cell, nothing h_max or more above the feet plane
    const int nf = std::max(2, static_cast<int>(std::ceil(2 * hl / pr_)) + 1);
    const int nl = std::max(2, static_cast<int>(std::ceil(2 * hw / pr_)) + 1);
    for (int i = 0; i < nf; ++i)
      for (int j = 0; j < nl; ++j) {
        const double f = -hl + 2 * hl * i / (nf - 1), l = -hw + 2 * hw * j / (nl - 1);
        const Point2 w = world(f, l);
        const Cell sc = m.cell_of(w);
        if (!m.contains(sc)) return "off map";
        if (cls_[cell_index(sc.row / k_, sc.col / k_)] == kObstacle) return "obstacle";
        const double h = m.at(sc.row, sc.col);
        if (std::isfinite(h) && h - (a + b * f + c * l) >= params_.h_max) return "body contact";
      }
    return nullptr;
  }

  MethodResult plan(Point2 start, Point2 goal) override {
    MethodResult out;
    const auto t0 = Clock::now();
    const ElevationMap& m = *map_;
    const int H = o_.headings;
    const double dth = 2 * kPi / H;
    const auto yaw_of = [&](int hb) { return hb * dth; };
    const auto state_of = [&](double x, double y, int hb) -> long {
      const Cell mc = m.cell_of({x, y});
      if (!m.contains(mc)) return -1;
      return static_cast<long>(cell_index(mc.row / k_, mc.col / k_)) * H + hb;
    };
    const auto tcost = [&](double x, double y) {
      const Cell mc = m.cell_of({x, y});
      return cost_[cell_index(mc.row / k_, mc.col / k_)];
    };
    const auto finish = [&](const char* note) {
      out.note = note;
      out.plan_ms = ms_since(t0);
      return out;
    };
    bool goal_ok = false;
    for (int hb = 0; hb < H && !goal_ok; ++hb) goal_ok = check_pose(goal.x, goal.y, yaw_of(hb)) == nullptr;
    if (!goal_ok) return finish("goal pose not traversable at any heading");

    if (++gen_ == 0) {  // stamps wrapped: clear them
      std::fill(stamp_.begin(), stamp_.end(), 0);
      std::fill(closed_.begin(), closed_.end(), 0);
      gen_ = 1;
    }
    nodes_.clear();
    using Entry = std::tuple<double, std::uint64_t, int>;  // f, insertion order, node
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
    std::uint64_t seq = 0;
    const auto h = [&](double x, double y) { return std::max(0.0, std::hypot(goal.x - x, goal.y - y) - o_.goal_tol); };
    const auto push = [&](double x, double y, int hb, double g, int parent, long st) {
      stamp_[st] = gen_;
      best_[st] = static_cast<int>(nodes_.size());
      nodes_.push_back({x, y, hb, g, parent});
      open.emplace(g + h(x, y), seq++, best_[st]);
    };
    for (int hb = 0; hb < H; ++hb) {  // the start heading is free (the interface plans positions)
      const long st = state_of(start.x, start.y, hb);
      if (st >= 0 && check_pose(start.x, start.y, yaw_of(hb)) == nullptr) push(start.x, start.y, hb, 0.0, -1, st);
    }
    if (open.empty()) return finish("start pose not traversable at any heading");

    // motion primitives: heading change in bins and whether it moves (arc length o_.step)
    struct Prim {
      int dh;
      bool moves;
    };
    static constexpr std::array<Prim, 7> prims{{{0, true}, {1, true}, {-1, true}, {2, true}, {-2, true}, {1, false}, {-1, false}}};
    long expansions = 0;
    int reached = -1;
    while (!open.empty()) {
      const int ni = std::get<2>(open.top());
      open.pop();
      const Node n = nodes_[ni];
      const long st = state_of(n.x, n.y, n.hb);
      if (closed_[st] == gen_ || best_[st] != ni) continue;  // closed, or replaced by a cheaper node
      closed_[st] = gen_;
      if (std::hypot(goal.x - n.x, goal.y - n.y) <= o_.goal_tol) {
        reached = ni;
        break;
      }
      if (++expansions > o_.max_expansions) break;
      const double th = yaw_of(n.hb), s0 = tcost(n.x, n.y);
      for (const Prim& p : prims) {
        const int hb = ((n.hb + p.dh) % H + H) % H;
        const double dt = p.dh * dth;
        double x = n.x, y = n.y, g = n.g + o_.w_turn * std::abs(dt);
        if (p.moves) {
          if (p.dh == 0) {
            x += o_.step * std::cos(th);
            y += o_.step * std::sin(th);
          } else {
            const double r = o_.step / dt;  // signed turning radius
            x += r * (std::sin(th + dt) - std::sin(th));
            y -= r * (std::cos(th + dt) - std::cos(th));
          }
        } else {
          g += o_.w_inplace;
        }
        const long vs = state_of(x, y, hb);
        if (vs < 0 || closed_[vs] == gen_) continue;
        if (p.moves) g += o_.step * (1.0 + o_.w_trav * 0.5 * (s0 + tcost(x, y)));
        if (stamp_[vs] == gen_ && g >= nodes_[best_[vs]].g) continue;
        if (check_pose(x, y, yaw_of(hb)) != nullptr) continue;
        push(x, y, hb, g, ni, vs);
      }
    }
    if (reached < 0) {
      out.plan_ms = ms_since(t0);
      out.note = expansions > o_.max_expansions ? "expansion limit reached" : "no traversable pose sequence";
      return out;
    }
    std::vector<Point2> pts;
    for (int v = reached; v >= 0; v = nodes_[v].parent) {
      const Point2 p{nodes_[v].x, nodes_[v].y};
      if (pts.empty() || std::hypot(p.x - pts.back().x, p.y - pts.back().y) > 1e-9) pts.push_back(p);
    }
    std::reverse(pts.begin(), pts.end());
    if (std::hypot(goal.x - pts.back().x, goal.y - pts.back().y) > 1e-9) pts.push_back(goal);
    for (const Point2& p : pts) {
      double z = risk_->evaluate_node(p).z;
      if (!std::isfinite(z)) z = m.height_at(p);
      out.path.push_back({p.x, p.y, z});
    }
    out.found = true;
    out.note = std::to_string(expansions) + " poses expanded, " + std::to_string(nodes_.size()) + " generated";
    out.plan_ms = ms_since(t0);
    return out;
  }

 private:
  struct Node {
    double x, y;
    int hb;
    double g;
    int parent;
  };

  std::size_t cell_index(int I, int J) const { return static_cast<std::size_t>(I) * cc_ + J; }

  // The hybrid map: class, slope cost and the exempt / blocked flags of every planning cell.
  void classify() {
    const ElevationMap& m = *map_;
    const double res = m.resolution();
    k_ = std::max(1, static_cast<int>(std::lround(o_.plan_res / res)));
    pr_ = k_ * res;
    rc_ = (m.rows() + k_ - 1) / k_;
    cc_ = (m.cols() + k_ - 1) / k_;
    const std::size_t n = static_cast<std::size_t>(rc_) * cc_;
    cls_.assign(n, kObstacle);
    cost_.assign(n, 1.0f);
    flags_.assign(n, 0);
    const int mw = std::max(0, static_cast<int>(std::lround((o_.window_half - pr_ / 2) / res)));
    const double max_slope = std::max(o_.max_roll, o_.max_pitch);
    for (int I = 0; I < rc_; ++I)
      for (int J = 0; J < cc_; ++J) {
        const int r0 = I * k_, r1 = std::min(m.rows(), r0 + k_), c0 = J * k_, c1 = std::min(m.cols(), c0 + k_);
        bool unknown = false;
        double step = 0;
        for (int r = r0; r < r1; ++r)
          for (int c = c0; c < c1; ++c) {
            const float z = m.at(r, c);
            if (std::isnan(z)) {
              unknown = true;
              continue;
            }
            static constexpr int dr[] = {1, -1, 0, 0}, dc[] = {0, 0, 1, -1};
            for (int q = 0; q < 4; ++q) {
              const int rr = r + dr[q], cc = c + dc[q];
              if (rr < 0 || cc < 0 || rr >= m.rows() || cc >= m.cols()) continue;
              const float zn = m.at(rr, cc);
              if (!std::isnan(zn)) step = std::max(step, static_cast<double>(std::abs(zn - z)));
            }
          }
        // least-squares plane over the window (coordinates relative to the block's centre)
        const double rcen = (r0 + r1 - 1) / 2.0, ccen = (c0 + c1 - 1) / 2.0;
        double S[3][3] = {}, T[3] = {};
        int cnt = 0;
        const int wr0 = std::max(0, r0 - mw), wr1 = std::min(m.rows(), r1 + mw);
        const int wc0 = std::max(0, c0 - mw), wc1 = std::min(m.cols(), c1 + mw);
        for (int r = wr0; r < wr1; ++r)
          for (int c = wc0; c < wc1; ++c) {
            const float z = m.at(r, c);
            if (std::isnan(z)) continue;
            const double v[3] = {1.0, (c - ccen) * res, -(r - rcen) * res};
            for (int i = 0; i < 3; ++i) {
              for (int j = 0; j < 3; ++j) S[i][j] += v[i] * v[j];
              T[i] += v[i] * z;
            }
            ++cnt;
          }
        const std::size_t ci = cell_index(I, J);
        if (unknown || cnt < 3 || step >= params_.h_max) continue;  // obstacle
        const double det = S[0][0] * (S[1][1] * S[2][2] - S[1][2] * S[2][1]) -
                           S[0][1] * (S[1][0] * S[2][2] - S[1][2] * S[2][0]) +
                           S[0][2] * (S[1][0] * S[2][1] - S[1][1] * S[2][0]);
        if (std::abs(det) < 1e-18) continue;
        const auto solve = [&](int col) {  // Cramer's rule
          double A[3][3];
          for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) A[i][j] = j == col ? T[i] : S[i][j];
          return (A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                  A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0])) /
                 det;
        };
        const double a = solve(0), gx = solve(1), gy = solve(2);
        double rough = 0;
        for (int r = wr0; r < wr1; ++r)
          for (int c = wc0; c < wc1; ++c) {
            const float z = m.at(r, c);
            if (!std::isnan(z)) rough = std::max(rough, std::abs(z - (a + gx * (c - ccen) * res - gy * (r - rcen) * res)));
          }
        const double slope = std::atan(std::hypot(gx, gy));
        if (slope > max_slope || rough >= params_.h_max) continue;  // obstacle
        const bool free = slope <= o_.free_slope && rough < o_.free_rough * params_.h_max &&
                          step < o_.free_step * params_.h_max;
        cls_[ci] = free ? kFree : kCare;
        cost_[ci] = static_cast<float>(std::min(1.0, slope / max_slope));
      }
    // exempt: no non-free cell (nor the map's edge) within the footprint's reach from anywhere in
    // the cell; blocked: an obstacle cell's centre inside the footprint's inscribed circle
    const double reach = std::hypot(params_.r_exp / 2, params_.r_robot) + pr_ * std::sqrt(2.0);
    const double inner = std::min(params_.r_exp / 2, params_.r_robot) - pr_ * std::sqrt(2.0);
    const int R = static_cast<int>(std::ceil(reach / pr_));
    std::vector<std::uint8_t> near(n, 0);
    for (int I = 0; I < rc_; ++I)
      for (int J = 0; J < cc_; ++J) {
        const std::uint8_t c = cls_[cell_index(I, J)];
        if (c == kFree) continue;
        for (int dI = -R; dI <= R; ++dI)
          for (int dJ = -R; dJ <= R; ++dJ) {
            const int a = I + dI, b = J + dJ;
            if (a < 0 || b < 0 || a >= rc_ || b >= cc_) continue;
            const double d = pr_ * std::hypot(dI, dJ);
            if (d <= reach) near[cell_index(a, b)] = 1;
            if (c == kObstacle && d < inner) flags_[cell_index(a, b)] |= kBlocked;
          }
      }
    for (int I = 0; I < rc_; ++I)
      for (int J = 0; J < cc_; ++J) {
        const double cx = (J * k_ + k_ / 2.0) * res, cy = (I * k_ + k_ / 2.0) * res;  // from the NW corner
        const bool edge = cx < reach || cy < reach || m.cols() * res - cx < reach || m.rows() * res - cy < reach;
        if (!near[cell_index(I, J)] && !edge) flags_[cell_index(I, J)] |= kExempt;
      }
  }

  Params params_;
  Options o_;
  const ElevationMap* map_ = nullptr;
  std::optional<RiskModel> risk_;
  int k_ = 1, rc_ = 0, cc_ = 0;
  double pr_ = 0.1;
  std::vector<std::uint8_t> cls_, flags_;
  std::vector<float> cost_;
  std::vector<int> best_;
  std::vector<std::uint32_t> stamp_, closed_;
  std::uint32_t gen_ = 0;
  std::vector<Node> nodes_;
};
}  // namespace

std::unique_ptr<Method> make_thybrid(const Params& params) { return std::make_unique<THybrid>(params); }

namespace thybrid_detail {
/// The footprint check of T-Hybrid on `map` (classifies the map first): "" when the robot can
/// stand at (x, y) with heading yaw [rad], else why not. For tests; not in eval.hpp.
std::string check_pose(const ElevationMap& map, const Params& params, double x, double y, double yaw) {
  THybrid t(params);
  t.init(map, {x, y});
  const char* why = t.check_pose(x, y, yaw);
  return why ? why : "";
}
}  // namespace thybrid_detail

}  // namespace trg::eval
