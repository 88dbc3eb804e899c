// The T-Hybrid baseline (Liu et al., IROS 2023, arXiv 2303.05304) behind the Method interface,
// following the method of the authors' implementation (nubot-nudt/T-Hybrid-planner), written
// anew for this project (none of their code is used):
//  - hybrid map: 0.3 m cells; a cell is an obstacle of the 2D grid when the plane fitted over its
//    3 x 3-cell window is too steep or its own heights stray too far from that plane; every other
//    cell keeps the 2.5D data the search needs (plane normal and roughness);
//  - pose-aware Hybrid A*: a pose is valid when the footprint covers no 2D obstacle cell and the
//    pitch and roll the robot would have on its cell's plane at that heading, and the cell's
//    roughness, are within limits; the step cost is the pose's traversability cost.
// docs/thybrid.md says where each part comes from and lists every deliberate difference.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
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
constexpr double kInf = std::numeric_limits<double>::infinity();

/// Every knob of the baseline. Values marked "theirs" are the authors' (constants.h,
/// node3d.cpp, algorithm.cpp, terrain_analysis.cpp). The attitude limits are theirs and belong
/// to the method, not to any evaluator: nothing here reads the traversal simulators' limits.
/// The two length limits (outlier, roughness) are scaled to the robot through its planner
/// profile's h_max (see docs/thybrid.md).
struct Options {
  double cell = 0.3;               ///< hybrid-map and search cell [m] (theirs: gridSize 0.3)
  int window = 1;                  ///< plane-fit window half-width in cells: 3 x 3 cells (theirs)
  double max_climb = 0.30;         ///< pitch limit nose up, driving uphill [rad] (theirs: thetaYmin -0.3)
  double max_descent = 0.25;       ///< pitch limit nose down, driving downhill [rad] (theirs: thetaYmax 0.25)
  double max_roll = 0.18;          ///< roll limit [rad] (theirs: thetaXmax 0.18)
  double max_slope = 0.30;         ///< a cell whose plane is steeper is a 2D obstacle [rad] (theirs:
                                   ///< Plane_angle > 0.3 in terrain_analysis)
  double w_pitch = 0.4, w_roll = 0.4, w_rough = 0.3;  ///< traversability weights (theirs)
  double w_trav = 4.0;             ///< traversability cost factor (theirs: traverPenality)
  double pen_turn = 1.05;          ///< primitive changed (theirs: penaltyTurning)
  double pen_reverse = 2.0;        ///< reverse primitive (theirs: penaltyReversing)
  double pen_cod = 2.0;            ///< change of driving direction (theirs: penaltyCOD)
  int headings = 72;               ///< heading bins, 5 deg (theirs)
  double radius = 1.8;             ///< arc radius [m] (theirs: r = 6 cells of 0.3 m)
  double dtheta = 0.1178097;       ///< heading change of an arc [rad], 6.75 deg (theirs)
  double goal_tol = 0.3;           ///< goal reached within this 2D distance [m] (theirs: 1 cell)
  double tie = 0.003;              ///< same-state replacement tie breaker [m] (theirs: 0.01 cell)
  double min_risk = 0.03;          ///< floor of a step's traversability cost (ours, see the doc)
  long max_expansions = 500'000;   ///< theirs: 80,000 on a 27 m x 15 m map
};

enum Cls : std::uint8_t { kTrav = 0, kObstacle = 1, kNoData = 2 };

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

  /// The pose check: nullptr when the robot can stand at (x, y) with heading yaw, else why
  /// not; `risk` gets the pose's traversability cost (0.4 pitch + 0.4 roll + 0.3 roughness,
  /// each as a fraction of its limit; pitch against the climb or the descent limit).
  const char* check_pose(double x, double y, double yaw, double* risk = nullptr) const {
    const ElevationMap& m = *map_;
    const Cell mc = m.cell_of({x, y});
    if (!m.contains(mc)) return "off map";
    const std::size_t ci = cell_index(mc.row / k_, mc.col / k_);
    if (cls_[ci] == kObstacle) return "obstacle";
    if (cls_[ci] == kNoData) return "no terrain data";
    const double ch = std::cos(yaw), sh = std::sin(yaw);
    if (const char* why = footprint_hits(x, y, ch, sh)) return why;
    // attitude of the robot on the cell's plane: forward axis in the plane under the heading,
    // lateral axis perpendicular to it (ZYX Euler angles of that frame)
    const double gx = gx_[ci], gy = gy_[ci];
    const double b = gx * ch + gy * sh;   // slope along the heading
    const double c = -gx * sh + gy * ch;  // slope to the left
    const double pitch = std::atan(b);  // > 0 nose up (climbing)
    const double pf = pitch >= 0 ? pitch / o_.max_climb : -pitch / o_.max_descent;
    const double rf = std::abs(std::atan(c / std::sqrt(1 + b * b))) / o_.max_roll;
    const double df = rough_[ci];
    if (pf >= 1) return "pitch";
    if (rf >= 1) return "roll";
    if (df >= 1) return "rough";
    if (risk) *risk = o_.w_pitch * pf + o_.w_roll * rf + o_.w_rough * df;
    return nullptr;
  }

  MethodResult plan(Point2 start, Point2 goal) override {
    MethodResult out;
    const auto t0 = Clock::now();
    const ElevationMap& m = *map_;
    const int H = o_.headings;
    const double dbin = 2 * kPi / H;
    const auto finish = [&](std::string note) {
      out.note = std::move(note);
      out.plan_ms = ms_since(t0);
      return out;
    };
    const auto bin_of = [&](double t) { return std::clamp(static_cast<int>(t / dbin), 0, H - 1); };
    const auto cell_of = [&](double x, double y) -> long {
      const Cell mc = m.cell_of({x, y});
      if (!m.contains(mc)) return -1;
      return static_cast<long>(cell_index(mc.row / k_, mc.col / k_));
    };
    bool goal_ok = false;
    for (int hb = 0; hb < H && !goal_ok; ++hb) goal_ok = check_pose(goal.x, goal.y, hb * dbin) == nullptr;
    if (!goal_ok) return finish("goal pose not traversable at any heading");
    std::vector<int> seeds;
    for (int hb = 0; hb < H; ++hb)
      if (check_pose(start.x, start.y, hb * dbin) == nullptr) seeds.push_back(hb);
    if (seeds.empty()) return finish("start pose not traversable at any heading");

    // holonomic-with-obstacles heuristic: 8-connected distance to the goal over the 2D grid
    grid_distances(cell_of(goal.x, goal.y));
    const long start_cell = cell_of(start.x, start.y);
    if (!std::isfinite(dist_[start_cell])) return finish("no path on the 2D grid");
    // ... and the non-holonomic-without-obstacles one: the shortest forward or reverse
    // arc-then-straight path (radius o_.radius) to the goal point, whose heading is free
    const Point2 goal_off = offset_in_cell(goal);
    const double R = o_.radius;
    const auto h = [&](double x, double y, double t, long cell) {
      const double ct = std::cos(t), st = std::sin(t);
      const double px = (goal.x - x) * ct + (goal.y - y) * st, py = -(goal.x - x) * st + (goal.y - y) * ct;
      double nh = kInf;
      for (double side : {1.0, -1.0}) {
        const double qy = side * py - R;  // goal relative to the turning circle's centre
        for (double dir : {1.0, -1.0}) {
          const double qx = dir * px, dc = std::hypot(qx, qy);
          if (dc < R) continue;  // inside this turning circle: no arc-then-straight path
          double phi = std::atan2(qy, qx) - std::acos(std::min(1.0, R / dc)) + kPi / 2;
          phi = std::fmod(phi + 4 * kPi, 2 * kPi);
          nh = std::min(nh, R * phi + std::sqrt(std::max(0.0, dc * dc - R * R)));
        }
      }
      if (!std::isfinite(nh)) nh = std::hypot(px, py);
      const Point2 off = offset_in_cell({x, y});
      return std::max(nh, dist_[cell] - std::hypot(off.x - goal_off.x, off.y - goal_off.y));
    };

    if (++gen_ == 0) {  // stamps wrapped: clear them
      std::fill(stamp_.begin(), stamp_.end(), 0);
      std::fill(closed_.begin(), closed_.end(), 0);
      gen_ = 1;
    }
    nodes_.clear();
    using Entry = std::tuple<double, std::uint64_t, int>;  // f, insertion order, node
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
    std::uint64_t seq = 0;
    const auto push = [&](const Node& n) {
      stamp_[n.state] = gen_;
      closed_[n.state] = 0;  // a same-state successor re-opens its predecessor's state
      best_[n.state] = static_cast<int>(nodes_.size());
      nodes_.push_back(n);
      open.emplace(n.g + n.h, seq++, best_[n.state]);
    };
    for (int hb : seeds) {
      const double t = hb * dbin;
      push({start.x, start.y, t, 0.0, h(start.x, start.y, t, start_cell), -1, 0, start_cell * H + hb});
    }

    // primitives 0-2 forward (straight, left, right), 3-5 the same driven in reverse
    const double step = o_.radius * o_.dtheta;
    const double adx = o_.radius * std::sin(o_.dtheta), ady = o_.radius * (1 - std::cos(o_.dtheta));
    const std::array<double, 3> pdx{step, adx, adx}, pdy{0.0, ady, -ady}, pdt{0.0, o_.dtheta, -o_.dtheta};
    const auto penalty = [&](int from, int to) {
      const bool rev = to >= 3, was_rev = from >= 3;
      double p = rev ? o_.pen_reverse : 1.0;
      if (from != to) p *= o_.pen_turn * (rev != was_rev ? o_.pen_cod : 1.0);
      return p;
    };

    long expansions = 0;
    int reached = -1;
    while (!open.empty()) {
      const int ni = std::get<2>(open.top());
      open.pop();
      const Node n = nodes_[ni];
      if (closed_[n.state] == gen_ || best_[n.state] != ni) continue;  // closed, or replaced
      closed_[n.state] = gen_;
      if (std::hypot(goal.x - n.x, goal.y - n.y) <= o_.goal_tol) {
        reached = ni;
        break;
      }
      if (++expansions > o_.max_expansions) break;
      const double ct = std::cos(n.t), st = std::sin(n.t);
      for (int pi = 0; pi < 6; ++pi) {
        const int q = pi % 3;
        const double sgn = pi < 3 ? 1.0 : -1.0;
        const double x = n.x + sgn * pdx[q] * ct - pdy[q] * st;
        const double y = n.y + sgn * pdx[q] * st + pdy[q] * ct;
        double t = std::fmod(n.t + sgn * pdt[q], 2 * kPi);
        if (t < 0) t += 2 * kPi;
        const long cell = cell_of(x, y);
        if (cell < 0 || !std::isfinite(dist_[cell])) continue;  // off the map, or cut off from the goal
        const long vs = cell * H + bin_of(t);
        const bool same = vs == n.state;
        if (closed_[vs] == gen_ && !same) continue;
        double r = 0;
        if (check_pose(x, y, t, &r) != nullptr) continue;
        const double g = n.g + step * o_.w_trav * std::max(r, o_.min_risk) * penalty(n.prim, pi);
        const bool is_open = stamp_[vs] == gen_ && closed_[vs] != gen_;
        if (is_open && !same && g >= nodes_[best_[vs]].g) continue;
        Node s{x, y, t, g, h(x, y, t, cell), ni, pi, vs};
        if (same) {  // still in the predecessor's state: replace it if not worse and nearer
          if (s.g + s.h > n.g + n.h + o_.tie || s.h >= n.h) continue;
          s.parent = n.parent;
        }
        push(s);
      }
    }
    if (reached < 0) {
      return finish(expansions > o_.max_expansions ? "expansion limit reached" : "no traversable pose sequence");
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
    return finish(std::to_string(expansions) + " poses expanded, " + std::to_string(nodes_.size()) + " generated");
  }

 private:
  struct Node {
    double x, y, t;  ///< continuous pose
    double g, h;
    int parent;
    int prim;    ///< primitive that reached it (0 for the start)
    long state;  ///< cell * headings + heading bin
  };

  std::size_t cell_index(int I, int J) const { return static_cast<std::size_t>(I) * cc_ + J; }

  /// (x, y) relative to the south-west corner of its planning cell [m].
  Point2 offset_in_cell(Point2 p) const {
    const ElevationMap& m = *map_;
    const double u = (p.x - m.x_min()) / pr_, v = (m.y_max() - p.y) / pr_;
    return {(u - std::floor(u)) * pr_, (1 - (v - std::floor(v))) * pr_};
  }

  /// "obstacle" when the r_exp x 2 r_robot rectangle at (x, y), heading (ch, sh), overlaps a 2D
  /// obstacle (or no-data) cell, "off map" when it leaves the map, else nullptr. Exact
  /// rectangle-square overlap by separating axes.
  const char* footprint_hits(double x, double y, double ch, double sh) const {
    const ElevationMap& m = *map_;
    const double a = params_.r_exp / 2, w = params_.r_robot, s = pr_ / 2;
    const double ex = a * std::abs(ch) + w * std::abs(sh), ey = a * std::abs(sh) + w * std::abs(ch);
    if (x - ex < m.x_min() || x + ex > m.x_max() || y - ey < m.y_min() || y + ey > m.y_max()) return "off map";
    const int j0 = static_cast<int>(std::floor((x - ex - m.x_min()) / pr_));
    const int j1 = static_cast<int>(std::floor((x + ex - m.x_min()) / pr_));
    const int i0 = static_cast<int>(std::floor((m.y_max() - (y + ey)) / pr_));
    const int i1 = static_cast<int>(std::floor((m.y_max() - (y - ey)) / pr_));
    const double sa = s * (std::abs(ch) + std::abs(sh));
    for (int I = std::max(0, i0); I <= std::min(rc_ - 1, i1); ++I)
      for (int J = std::max(0, j0); J <= std::min(cc_ - 1, j1); ++J) {
        if (cls_[cell_index(I, J)] == kTrav) continue;
        const double dx = m.x_min() + (J + 0.5) * pr_ - x, dy = m.y_max() - (I + 0.5) * pr_ - y;
        if (std::abs(dx) >= s + ex || std::abs(dy) >= s + ey) continue;
        if (std::abs(dx * ch + dy * sh) >= a + sa || std::abs(-dx * sh + dy * ch) >= w + sa) continue;
        return "obstacle";
      }
    return nullptr;
  }

  /// Dijkstra from the goal's cell over the 2D grid (non-obstacle cells, 8-connected, centre
  /// to centre distances): the distance of every cell to the goal, infinite when cut off.
  void grid_distances(long goal_cell) {
    dist_.assign(cls_.size(), kInf);
    using E = std::pair<double, long>;
    std::priority_queue<E, std::vector<E>, std::greater<>> q;
    dist_[goal_cell] = 0;
    q.emplace(0.0, goal_cell);
    const double diag = pr_ * std::sqrt(2.0);
    while (!q.empty()) {
      const auto [d, c] = q.top();
      q.pop();
      if (d > dist_[c]) continue;
      const int I = static_cast<int>(c / cc_), J = static_cast<int>(c % cc_);
      for (int dI = -1; dI <= 1; ++dI)
        for (int dJ = -1; dJ <= 1; ++dJ) {
          if (!dI && !dJ) continue;
          const int a = I + dI, b = J + dJ;
          if (a < 0 || b < 0 || a >= rc_ || b >= cc_) continue;
          const long n = static_cast<long>(cell_index(a, b));
          if (cls_[n] != kTrav) continue;
          const double nd = d + (dI && dJ ? diag : pr_);
          if (nd < dist_[n]) {
            dist_[n] = nd;
            q.emplace(nd, n);
          }
        }
    }
  }

  // The hybrid map: per planning cell its class, and for traversable cells the gradient of the
  // window plane and the roughness (mean distance from that plane / (h_max / 2)).
  void classify() {
    const ElevationMap& m = *map_;
    const double res = m.resolution();
    k_ = std::max(1, static_cast<int>(std::lround(o_.cell / res)));
    pr_ = k_ * res;
    rc_ = (m.rows() + k_ - 1) / k_;
    cc_ = (m.cols() + k_ - 1) / k_;
    const std::size_t n = static_cast<std::size_t>(rc_) * cc_;
    cls_.assign(n, kNoData);
    gx_.assign(n, 0.0f);
    gy_.assign(n, 0.0f);
    rough_.assign(n, 1.0f);
    std::vector<double> own;
    for (int I = 0; I < rc_; ++I)
      for (int J = 0; J < cc_; ++J) {
        const int r0 = I * k_, r1 = std::min(m.rows(), r0 + k_), c0 = J * k_, c1 = std::min(m.cols(), c0 + k_);
        const int wr0 = std::max(0, r0 - o_.window * k_), wr1 = std::min(m.rows(), r1 + o_.window * k_);
        const int wc0 = std::max(0, c0 - o_.window * k_), wc1 = std::min(m.cols(), c1 + o_.window * k_);
        // least-squares plane z = a + gx x + gy y over the window (x east, y north, from the
        // block's centre)
        const double rcen = (r0 + r1 - 1) / 2.0, ccen = (c0 + c1 - 1) / 2.0;
        double S[3][3] = {}, T[3] = {};
        int cnt = 0, own_cnt = 0;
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
            if (r >= r0 && r < r1 && c >= c0 && c < c1) ++own_cnt;
          }
        if (cnt < 3 || own_cnt == 0) continue;  // no terrain data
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
        const std::size_t ci = cell_index(I, J);
        cls_[ci] = kObstacle;
        if (std::atan(std::hypot(gx, gy)) > o_.max_slope) continue;  // too steep at any heading
        // distances from the plane: the cell's own heights (extremes trimmed) decide obstacle,
        // the window's mean is the roughness
        const double norm = std::sqrt(1 + gx * gx + gy * gy);
        double sum = 0;
        own.clear();
        for (int r = wr0; r < wr1; ++r)
          for (int c = wc0; c < wc1; ++c) {
            const float z = m.at(r, c);
            if (std::isnan(z)) continue;
            const double d = (z - (a + gx * (c - ccen) * res - gy * (r - rcen) * res)) / norm;
            sum += std::abs(d);
            if (r >= r0 && r < r1 && c >= c0 && c < c1) own.push_back(d);
          }
        std::sort(own.begin(), own.end());
        const std::size_t trim = own.size() > 4 ? 2 : 0;
        if (std::max(std::abs(own[trim]), std::abs(own[own.size() - 1 - trim])) > params_.h_max) continue;
        cls_[ci] = kTrav;
        gx_[ci] = static_cast<float>(gx);
        gy_[ci] = static_cast<float>(gy);
        rough_[ci] = static_cast<float>(sum / cnt / (params_.h_max / 2));
      }
  }

  Params params_;
  Options o_;
  const ElevationMap* map_ = nullptr;
  std::optional<RiskModel> risk_;
  int k_ = 1, rc_ = 0, cc_ = 0;
  double pr_ = 0.3;
  std::vector<std::uint8_t> cls_;
  std::vector<float> gx_, gy_, rough_;
  std::vector<double> dist_;
  std::vector<int> best_;
  std::vector<std::uint32_t> stamp_, closed_;
  std::uint32_t gen_ = 0;
  std::vector<Node> nodes_;
};
}  // namespace

std::unique_ptr<Method> make_thybrid(const Params& params) { return std::make_unique<THybrid>(params); }

namespace thybrid_detail {
/// The pose check of T-Hybrid on `map` (builds the hybrid map first): "" when the robot can
/// stand at (x, y) with heading yaw [rad], else why not. For tests; not in eval.hpp.
std::string check_pose(const ElevationMap& map, const Params& params, double x, double y, double yaw) {
  THybrid t(params);
  t.init(map, {x, y});
  const char* why = t.check_pose(x, y, yaw);
  return why ? why : "";
}
}  // namespace thybrid_detail

}  // namespace trg::eval
