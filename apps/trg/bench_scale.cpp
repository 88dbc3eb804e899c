// `trg bench scale` (issue 8, "Scale"): how graph build, planning and local updates grow with the
// terrain. Generates a deterministic synthetic terrain of S m x S m, builds the graph over it from
// a corner, plans a long path across it, runs local updates of a 10 m x 10 m window along the path
// (the truth there has walls the prior map lacks) and reports time and peak memory per phase.
// App layer: the build on --threads (the core's Parallel hook), everything else on one thread, so that the figures are the core's.
#include "bench_scale.hpp"
#include "progress.hpp"

#include "service/workers.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "trg/atomic_file.hpp"
#include "trg/builder.hpp"
#include "trg/io.hpp"
#include "trg/manager.hpp"
#include "trg/planner.hpp"
#include "trg/render.hpp"
#include "trg/risk.hpp"
#include "trg/traversability_tif.hpp"

namespace trg::cli {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// A field of /proc/self/status in MB (VmHWM: peak resident memory, VmRSS: current); 0 if absent.
double proc_status_mb(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::string key = std::string(field) + ":";
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::stod(line.substr(key.size())) / 1024.0;
  return 0.0;
}
double peak_rss_mb() { return proc_status_mb("VmHWM"); }

std::string rss_note() { return fmt::format("peak RSS {:.0f} MB", peak_rss_mb()); }

// ---- terrain ----------------------------------------------------------------------------------

std::uint64_t mix64(std::uint64_t z) {  // splitmix64's finaliser
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// Value in [-1, 1) at lattice point (ix, iy) of the noise `salt`.
double lattice(std::int64_t ix, std::int64_t iy, std::uint64_t salt) {
  const std::uint64_t h = mix64(salt ^ mix64(static_cast<std::uint64_t>(ix) * 0xd1b54a32d192ed03ULL +
                                             static_cast<std::uint64_t>(iy)));
  return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
}

/// C2 blend 6t^5 - 15t^4 + 10t^3.
double quintic(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

/// Draws from a seed the same way on every standard library.
struct Draw {
  std::mt19937_64 rng;
  explicit Draw(std::uint64_t seed) : rng(seed) {}
  double unit() { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * unit(); }
};

/// One octave of value noise, evaluated a map row at a time: the lattice column and the blend
/// weight of every map column are the same for all rows, so they are computed once, and a row
/// costs one lookup, one multiply-add per cell plus two hashes per lattice column.
class NoiseOctave {
 public:
  NoiseOctave(double wavelength, double amplitude, std::uint64_t salt, double x_min, double res, int cols)
      : inv_(1.0 / wavelength), amp_(amplitude), salt_(salt), idx_(cols), t_(cols) {
    ix0_ = static_cast<std::int64_t>(std::floor((x_min + 0.5 * res) * inv_));
    for (int c = 0; c < cols; ++c) {
      const double fx = (x_min + (c + 0.5) * res) * inv_, fi = std::floor(fx);
      idx_[c] = static_cast<int>(static_cast<std::int64_t>(fi) - ix0_);
      t_[c] = quintic(fx - fi);
    }
    vals_.resize(static_cast<std::size_t>(idx_.back()) + 2);
  }

  /// acc[c] += amplitude * noise(x_c, y) for every column c of a row at height y [m].
  void add_row(double y, double* acc) {
    const double fy = y * inv_, fiy = std::floor(fy), ty = quintic(fy - fiy);
    const auto iy = static_cast<std::int64_t>(fiy);
    if (iy != cached_iy_ || ty != cached_ty_) {
      for (std::size_t k = 0; k < vals_.size(); ++k) {
        const auto ix = ix0_ + static_cast<std::int64_t>(k);
        const double a = lattice(ix, iy, salt_), b = lattice(ix, iy + 1, salt_);
        vals_[k] = amp_ * (a + (b - a) * ty);
      }
      cached_iy_ = iy;
      cached_ty_ = ty;
    }
    const double* v = vals_.data();
    const int* idx = idx_.data();
    const double* t = t_.data();
    const std::size_t n = idx_.size();
    for (std::size_t c = 0; c < n; ++c) {
      const double a = v[idx[c]], b = v[idx[c] + 1];
      acc[c] += a + (b - a) * t[c];
    }
  }

 private:
  double inv_, amp_;
  std::uint64_t salt_;
  std::int64_t ix0_ = 0;
  std::int64_t cached_iy_ = std::numeric_limits<std::int64_t>::min();
  double cached_ty_ = -1.0;
  std::vector<int> idx_;
  std::vector<double> t_;
  std::vector<double> vals_;  // lattice column values blended to the current row
};

/// A raised terrace: a cliff of height h along a segment (half-length a) and ramps on the other
/// three sides (plateau depth b, ramp length `ramp`). In the terrace's frame u runs along the
/// cliff, v away from it into the plateau.
struct Terrace {
  double cx, cy, ux, uy;  // cliff centre, unit vector along the cliff (the plateau is on +v)
  double a, b, h, ramp;
};

void add_terrace(std::vector<float>& heights, int rows, int cols, double res, double size, const Terrace& t) {
  const double vx = -t.uy, vy = t.ux;  // into the plateau
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (double su : {-1.0, 1.0})
    for (double sv : {0.0, 1.0}) {
      const double u = su * (t.a + t.ramp), v = sv * (t.b + t.ramp);
      const double x = t.cx + u * t.ux + v * vx, y = t.cy + u * t.uy + v * vy;
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  const int c0 = std::max(0, static_cast<int>(std::floor(x0 / res))), c1 = std::min(cols - 1, static_cast<int>(std::ceil(x1 / res)));
  const int r0 = std::max(0, static_cast<int>(std::floor((size - y1) / res)));
  const int r1 = std::min(rows - 1, static_cast<int>(std::ceil((size - y0) / res)));
  for (int r = r0; r <= r1; ++r) {
    const double dy = size - (r + 0.5) * res - t.cy;
    float* row = heights.data() + static_cast<std::size_t>(r) * cols;
    for (int c = c0; c <= c1; ++c) {
      const double dx = (c + 0.5) * res - t.cx;
      const double u = std::abs(dx * t.ux + dy * t.uy), v = dx * vx + dy * vy;
      if (v < 0.0 || v > t.b + t.ramp || u > t.a + t.ramp) continue;
      const double fu = u <= t.a ? 1.0 : quintic(1.0 - (u - t.a) / t.ramp);
      const double fv = v <= t.b ? 1.0 : quintic(1.0 - (v - t.b) / t.ramp);
      row[c] += static_cast<float>(t.h * fu * fv);
    }
  }
}

// ---- the bench --------------------------------------------------------------------------------

/// A standable point (eq. 1, enough terrain known) near `target`, kept `margin` inside the map:
/// the target itself if it is standable (first_k == 0), else points drawn at growing distances
/// 0.5 sqrt(k) m from it, k = first_k, first_k + 1, ... Returns false after 20000 draws.
bool standable_near(const RiskModel& risk, Point2 target, double margin, Draw& draw, Point2* out, int first_k = 0) {
  const ElevationMap& m = risk.map();
  const double lo_x = m.x_min() + margin, hi_x = m.x_max() - margin;
  const double lo_y = m.y_min() + margin, hi_y = m.y_max() - margin;
  for (int k = first_k; k < first_k + 20000; ++k) {
    Point2 p = target;
    if (k > 0) {
      const double r = 0.5 * std::sqrt(static_cast<double>(k)), a = draw.uniform(0.0, 2.0 * M_PI);
      p = {target.x + r * draw.unit() * std::cos(a), target.y + r * draw.unit() * std::sin(a)};
    }
    p.x = std::clamp(p.x, lo_x, hi_x);
    p.y = std::clamp(p.y, lo_y, hi_y);
    const NodeEval e = risk.evaluate_node(p);
    if (e.stable && e.known_fraction >= risk.params().min_known_fraction) {
      *out = p;
      return true;
    }
  }
  return false;
}

/// The point at arc length s along a polyline, and the unit tangent there.
Point2 point_along(const std::vector<Point3>& pts, double s, Point2* tangent) {
  double acc = 0.0;
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double dx = pts[i].x - pts[i - 1].x, dy = pts[i].y - pts[i - 1].y, len = std::hypot(dx, dy);
    if (len <= 0.0) continue;
    if (acc + len >= s || i + 1 == pts.size()) {
      const double f = std::clamp((s - acc) / len, 0.0, 1.0);
      *tangent = {dx / len, dy / len};
      return {pts[i - 1].x + f * dx, pts[i - 1].y + f * dy};
    }
    acc += len;
  }
  *tangent = {1.0, 0.0};
  return {pts.front().x, pts.front().y};
}

double xy_length(const std::vector<Point3>& pts) {
  double L = 0.0;
  for (std::size_t i = 1; i < pts.size(); ++i) L += std::hypot(pts[i].x - pts[i - 1].x, pts[i].y - pts[i - 1].y);
  return L;
}

/// A wall of the truth that the prior map lacks: a segment of half-length `half` centred at c
/// across direction d, 0.3 m thick, `height` m high.
struct Wall {
  Point2 c, d;
  double half = 2.0, height = 0.8;
  bool covers(Point2 p) const {
    const double dx = p.x - c.x, dy = p.y - c.y;
    const double along_path = dx * d.x + dy * d.y, across = -dx * d.y + dy * d.x;
    return std::abs(along_path) <= 0.15 && std::abs(across) <= half;
  }
};

struct CellRange {
  int r0, c0, n;  // an n x n block of cells
  bool contains(int r, int c) const { return r >= r0 && r < r0 + n && c >= c0 && c < c0 + n; }
};

std::string csv_safe(std::string s) {
  for (char& ch : s)
    if (ch == ',' || ch == '"' || ch == '\n') ch = ';';
  return s;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

ElevationMap scale_terrain(double size, double res, std::uint64_t seed) {
  if (!(size > 0.0) || !(res > 0.0) || !std::isfinite(size) || !std::isfinite(res))
    throw std::invalid_argument("terrain size and resolution must be positive");
  const double cells_side = std::round(size / res);
  if (cells_side < 8 || cells_side > 46000)
    throw std::invalid_argument(fmt::format("{} m at {} m is {} cells a side: use 8 to 46000", size, res, cells_side));
  const int n = static_cast<int>(cells_side);
  const double side = n * res;  // the map's true side [m]
  Draw draw(mix64(seed ^ 0x5ca1ab1eULL));

  // fractal hills: 8 octaves of value noise, 160 m down to 1.25 m, amplitude halved per octave
  std::vector<NoiseOctave> hills, ridge;
  double wavelength = 160.0, amplitude = 10.0;
  for (int k = 0; k < 8; ++k, wavelength *= 0.5, amplitude *= 0.5)
    hills.emplace_back(wavelength, amplitude, draw.rng(), 0.0, res, n);
  // ridges: (1 - |noise|)^2 of a 2-octave noise of 60 m, 5 m high: sharp crests, steep flanks
  ridge.emplace_back(60.0, 1.0 / 1.5, draw.rng(), 0.0, res, n);
  ridge.emplace_back(30.0, 0.5 / 1.5, draw.rng(), 0.0, res, n);
  const double ridge_h = 5.0;
  // large slope: a tilted plane, gradient 0.04 in a random direction
  const double tilt_a = draw.uniform(0.0, 2.0 * M_PI), tilt_x = 0.04 * std::cos(tilt_a), tilt_y = 0.04 * std::sin(tilt_a);

  std::vector<float> heights(static_cast<std::size_t>(n) * n);
  std::vector<double> acc(n), racc(n), tilt_row(n);
  for (int c = 0; c < n; ++c) tilt_row[c] = tilt_x * (c + 0.5) * res;
  for (int r = 0; r < n; ++r) {
    const double y = side - (r + 0.5) * res;
    std::fill(acc.begin(), acc.end(), tilt_y * y);
    std::fill(racc.begin(), racc.end(), 0.0);
    for (auto& o : hills) o.add_row(y, acc.data());
    for (auto& o : ridge) o.add_row(y, racc.data());
    float* row = heights.data() + static_cast<std::size_t>(r) * n;
    for (int c = 0; c < n; ++c) {
      const double q = 1.0 - std::min(1.0, std::abs(racc[c]));
      row[c] = static_cast<float>(acc[c] + tilt_row[c] + ridge_h * q * q);
    }
  }

  // cliffs: one raised or sunken terrace per 50 m x 50 m (at least one), cliff 0.5-2 m high,
  // 20-80 m long
  const int terraces = std::max(1, static_cast<int>(std::lround(side * side / 2500.0)));
  for (int k = 0; k < terraces; ++k) {
    Terrace t{};
    t.cx = draw.uniform(0.0, side);
    t.cy = draw.uniform(0.0, side);
    const double a = draw.uniform(0.0, 2.0 * M_PI);
    t.ux = std::cos(a);
    t.uy = std::sin(a);
    t.a = draw.uniform(10.0, 40.0);
    t.b = draw.uniform(8.0, 25.0);
    t.h = draw.uniform(0.5, 2.0) * (draw.unit() < 0.5 ? -1.0 : 1.0);
    t.ramp = 8.0;
    add_terrace(heights, n, n, res, side, t);
  }
  return ElevationMap(n, n, res, 0.0, side, std::move(heights));
}

int run_bench_scale(const BenchScaleOptions& o, const Params& base) {
  namespace fs = std::filesystem;
  if (!(o.size >= 12.0) || !std::isfinite(o.size))
    throw std::invalid_argument(fmt::format("--size {} m: must be at least 12 m (the update window is 10 m)", o.size));
  if (!(o.resolution > 0.0) || o.resolution > o.size / 100.0)
    throw std::invalid_argument(fmt::format("--resolution {} m: must be positive and at most size / 100", o.resolution));
  if (!(o.max_nodes >= 1.0) || o.max_nodes > std::numeric_limits<int>::max())
    throw std::invalid_argument(fmt::format("--max-nodes {}: must lie in [1, {}]", o.max_nodes, std::numeric_limits<int>::max()));
  if (o.updates < 1) throw std::invalid_argument("--updates must be at least 1");
  Params params = base;
  params.seed = o.seed;
  params.max_nodes = static_cast<int>(o.max_nodes);
  params.validate();
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) throw io::IoError("cannot create '" + o.out + "': " + ec.message());

  fmt::print("scale     {} m x {} m at {} m, seed {}; max_nodes = {} (set by --max-nodes; the Params default is {}); "
             "build on {}, the rest on one thread\n",
             o.size, o.size, o.resolution, o.seed, params.max_nodes, Params{}.max_nodes,
             o.threads == 1 ? std::string("one thread") : o.threads == 0 ? std::string("one thread per core") : fmt::format("{} threads", o.threads));
  fmt::print("          at start: {}\n", rss_note());
  std::fflush(stdout);

  // --- 1. terrain
  auto t0 = Clock::now();
  ElevationMap generated = scale_terrain(o.size, o.resolution, o.seed);
  const double gen_s = seconds_since(t0);
  const double cells = static_cast<double>(generated.rows()) * generated.cols();
  {
    const auto [lo, hi] = generated.height_range();
    fmt::print("terrain   {} x {} cells ({:.1f} M, {:.0f} MB of heights), z [{:.1f}, {:.1f}] m, generated in {:.2f} s; {}\n",
               generated.cols(), generated.rows(), cells / 1e6, cells * sizeof(float) / 1048576.0, lo, hi, gen_s,
               rss_note());
  }
  if (!o.save_terrain.empty()) {
    io::write_elevation_tif(o.save_terrain, generated);
    fmt::print("wrote     {} (the terrain)\n", o.save_terrain);
  }
  std::fflush(stdout);

  // --- 2. graph. The manager owns the only copy of the map; the truth of the updates is that
  // map plus walls, made window by window.
  GraphManager mgr(std::move(generated), params);
  const ElevationMap& map = mgr.map();
  const double S = map.x_max() - map.x_min();
  const RiskModel risk(map, params);
  Draw draw(mix64(o.seed ^ 0x57a27ULL));
  double standable_share = 0.0;
  {  // share of standable positions, from 20000 draws
    int ok = 0;
    for (int k = 0; k < 20000; ++k) ok += risk.evaluate_node({draw.uniform(1.0, S - 1.0), draw.uniform(1.0, S - 1.0)}).stable;
    standable_share = ok / 20000.0;
    fmt::print("          {:.1f} % of random positions are standable (eq. 1)\n", 100.0 * standable_share);
  }
  const double margin = std::min(5.0, 0.1 * S);
  // A start walled in by cliffs and ridges gives a small graph: then start elsewhere near the
  // corner. "Small": under 1 node per m^2 of standable terrain (an open terrain at the default
  // parameters holds about 6 per m^2).
  const double enough_nodes = std::min(1.0 * standable_share * S * S, 0.9 * params.max_nodes);
  Point2 start;
  BuildResult built;
  double build_s = 0.0;
  int build_threads = 1;
  for (int attempt = 0;; ++attempt) {
    const double in = std::min(10.0, 0.2 * S);  // the start's target, in from the south-west corner
    if (!standable_near(risk, {map.x_min() + in, map.y_min() + in}, margin, draw, &start, 64 * attempt * attempt))
      throw std::runtime_error("no standable start near the south-west corner");
    t0 = Clock::now();
    const GraphBuilder builder(map, params);
    service::WorkerPool pool(o.threads);
    const Parallel parallel = pool.parallel();
    build_threads = pool.workers();
    Progress progress("building graph");
    const double expected = expected_build_nodes(map, params);
    built = builder.build(start, [&](int nodes, int queued) {
      progress.update(std::min(0.99, nodes / expected), fmt::format("{} nodes, {} queued", nodes, queued), true);
    }, &parallel);
    progress.finish();
    build_s = seconds_since(t0);
    if (built.status != BuildStatus::Ok)
      throw std::runtime_error(fmt::format("cannot build from ({:.2f}, {:.2f}): {}", start.x, start.y, to_string(built.status)));
    if (built.graph.node_count() >= enough_nodes || attempt == 7) break;
    fmt::print("graph     from ({:.2f}, {:.2f}): only {} nodes in {:.2f} s: the start is walled in; another start\n", start.x,
               start.y, built.graph.node_count(), build_s);
  }
  const int nodes = built.graph.node_count();
  const int edges = built.graph.live_edge_count();
  int valid = 0;
  for (const Node& nd : built.graph.nodes()) valid += nd.state == NodeState::Valid;
  const bool truncated = built.stats.truncated;
  fmt::print("graph     from ({:.2f}, {:.2f}): {} nodes ({} valid), {} edges, {:.0f} MB, built in {:.2f} s "
             "({:.2f} us per node, {} samples, {} node / {} edge checks); {}\n",
             start.x, start.y, nodes, valid, edges, built.graph.memory_bytes() / 1048576.0, build_s, 1e6 * build_s / nodes,
             built.stats.samples, built.stats.node_checks, built.stats.edge_checks, rss_note());
  const double rss_build = peak_rss_mb();
  double build_one_s = std::nan("");
  if (o.one_thread_too && build_threads > 1) {
    t0 = Clock::now();
    const BuildResult one = GraphBuilder(map, params).build(start);
    build_one_s = seconds_since(t0);
    const bool same = one.graph.node_count() == nodes && one.graph.edge_count() == built.graph.edge_count();
    fmt::print("graph     on one thread: {:.2f} s, {} ({:.2f}x faster on {} threads)\n", build_one_s,
               same ? "the same graph" : "A DIFFERENT GRAPH", build_one_s / build_s, build_threads);
  }
  if (truncated) {
    const std::string warn = fmt::format(
        "!!! GRAPH TRUNCATED: the build stopped at max_nodes = {}; the graph does NOT cover the terrain. "
        "Raise --max-nodes. !!!",
        params.max_nodes);
    fmt::print("{}\n", warn);
    fmt::print(stderr, "warning: {}\n", warn);
  }
  std::fflush(stdout);
  mgr.adopt(std::move(built.graph));
  const Graph& graph = mgr.graph();

  // --- 3. plan
  t0 = Clock::now();
  Planner planner(graph, map, params);  // builds its search graph
  const double compact_ms = 1e3 * seconds_since(t0);
  const double rss_planner = peak_rss_mb();
  const double dist = std::min(300.0, 0.75 * S);
  const Point2 target{start.x + dist / std::sqrt(2.0), start.y + dist / std::sqrt(2.0)};
  Point2 goal;
  PlanResult plan;
  double plan_ms = std::nan("");
  int attempts = 0;
  for (; attempts < 10 && !plan.found(); ++attempts) {
    if (!standable_near(risk, target, margin, draw, &goal, 16 * attempts * attempts)) break;
    t0 = Clock::now();
    plan = planner.plan(start, goal);
    plan_ms = 1e3 * seconds_since(t0);
    if (!plan.found())
      fmt::print("plan      to ({:.2f}, {:.2f}): {} ({}); another goal\n", goal.x, goal.y, to_string(plan.status), plan.message);
  }
  const double path_m = plan.found() ? plan.metrics.length : std::nan("");
  if (plan.found())
    fmt::print("plan      ({:.2f}, {:.2f}) -> ({:.2f}, {:.2f}), straight line {:.1f} m: found (goal {} of {}), {:.1f} m, "
               "{} waypoints, {} nodes expanded, {:.2f} ms (compact copy built beforehand in {:.1f} ms); {}\n",
               start.x, start.y, goal.x, goal.y, plan.metrics.direct_distance, attempts, attempts, path_m,
               plan.metrics.nodes, plan.expanded, plan_ms, compact_ms, rss_note());
  else
    fmt::print("plan      NOT FOUND after {} goal(s): {}; {}\n", attempts, to_string(plan.status), rss_note());
  std::fflush(stdout);

  // --- 3b. ALT landmarks: the same query again with them (the same cost, fewer expansions)
  double alt_prepare_s = std::nan(""), plan_alt_ms = std::nan(""), plan_plain_warm_ms = std::nan("");
  int alt_expanded = 0;
  double rss_alt = rss_planner;
  // warm plans are timed as the median of 5 (one plan is a few ms: a single run is noise on a
  // shared machine)
  const auto median_plan_ms = [&](PlanResult* last) {
    std::vector<double> ms;
    for (int k = 0; k < 5; ++k) {
      t0 = Clock::now();
      PlanResult r = planner.plan(start, goal);
      ms.push_back(1e3 * seconds_since(t0));
      if (last) *last = std::move(r);
    }
    std::sort(ms.begin(), ms.end());
    return ms[2];
  };
  if (plan.found()) plan_plain_warm_ms = median_plan_ms(nullptr);  // the search again, warm, without landmarks
  if (o.landmarks > 0 && plan.found()) {
    t0 = Clock::now();
    planner.prepare_landmarks(o.landmarks);
    alt_prepare_s = seconds_since(t0);
    rss_alt = peak_rss_mb();
    PlanResult alt;
    plan_alt_ms = median_plan_ms(&alt);
    alt_expanded = alt.expanded;
    const PlannerInfo pi = planner.info();
    fmt::print("landmarks {} made in {:.2f} s ({:.0f} MB); the plan again (median of 5): {:.2f} ms against {:.2f} ms without ({:.1f}x), {} nodes "
               "expanded against {}, cost {} ({:.6f} / {:.6f}); {}\n",
               o.landmarks, alt_prepare_s, pi.landmark_bytes / 1048576.0, plan_alt_ms, plan_plain_warm_ms, plan_plain_warm_ms / plan_alt_ms,
               alt.expanded, plan.expanded, std::abs(alt.cost - plan.cost) <= 1e-9 * plan.cost ? "the same" : "DIFFERENT",
               alt.cost, plan.cost, rss_note());
  }
  std::fflush(stdout);

  // --- 4. local updates along the path (or along the straight line when there is none)
  std::vector<Point3> line = plan.found() ? plan.path.points
                                          : std::vector<Point3>{{start.x, start.y, 0.0}, {target.x, target.y, 0.0}};
  const double L = xy_length(line);
  const double res = map.resolution();
  const int w = static_cast<int>(std::lround(10.0 / res));
  std::vector<Wall> walls;
  std::vector<Point2> robots;
  for (int k = 0; k < o.updates; ++k) {
    Point2 tan;
    const Point2 p = point_along(line, (k + 0.5) / o.updates * L, &tan);
    robots.push_back(p);
    Point2 tw;
    const Point2 c = point_along(line, std::min(L, (k + 0.5) / o.updates * L + 3.0), &tw);
    walls.push_back({c, tan});
  }
  std::vector<CellRange> done;
  std::vector<double> update_ms, replan_ms, update_replan_ms;
  double replan_warm_ms = std::nan("");
  int replans_found = 0;
  UpdateStats total;
  for (int k = 0; k < o.updates; ++k) {
    const Point2 robot = robots[k];
    Cell nw = map.cell_of({robot.x - 5.0, robot.y + 5.0});
    nw.row = std::clamp(nw.row, 0, map.rows() - w);
    nw.col = std::clamp(nw.col, 0, map.cols() - w);
    ElevationMap local(w, w, res, map.x_min() + nw.col * res, map.y_max() - nw.row * res);
    for (int r = 0; r < w; ++r)
      for (int c = 0; c < w; ++c) {
        const int R = nw.row + r, C = nw.col + c;
        float h = map.at(R, C);  // the prior, or the truth where an earlier window brought it in
        const bool seen = std::any_of(done.begin(), done.end(), [&](const CellRange& d) { return d.contains(R, C); });
        if (!seen)
          for (const Wall& wl : walls)
            if (wl.covers(map.center_of({R, C}))) {
              h += static_cast<float>(wl.height);
              break;
            }
        local.at(r, c) = h;
      }
    done.push_back({nw.row, nw.col, w});
    t0 = Clock::now();
    const UpdateStats st = mgr.update(local, robot);
    update_ms.push_back(1e3 * seconds_since(t0));
    total.local_nodes += st.local_nodes;
    total.invalidated += st.invalidated;
    total.edges_removed += st.edges_removed;
    total.edges_added += st.edges_added;
    total.nodes_added += st.nodes_added;
    t0 = Clock::now();
    const PlanResult rp = planner.plan(robot, goal);  // patches the search graph first
    replan_ms.push_back(1e3 * seconds_since(t0));
    update_replan_ms.push_back(update_ms.back() + replan_ms.back());
    replans_found += rp.found();
    if (k == 0) {
      t0 = Clock::now();
      planner.plan(robot, goal);  // the same search without the refresh
      replan_warm_ms = 1e3 * seconds_since(t0);
    }
  }
  const double upd_med = median(update_ms), upd_max = *std::max_element(update_ms.begin(), update_ms.end());
  const double replan_first = replan_ms.front();
  fmt::print("update    {} windows of 10 m x 10 m along {:.0f} m ({} local nodes, {} invalidated, {} edges removed, {} added, "
             "{} nodes added in all): median {:.2f} ms, max {:.2f} ms; {}\n",
             o.updates, L, total.local_nodes, total.invalidated, total.edges_removed, total.edges_added, total.nodes_added,
             upd_med, upd_max, rss_note());
  const double ur_med = median(update_replan_ms), ur_max = *std::max_element(update_replan_ms.begin(), update_replan_ms.end());
  const PlannerInfo pinfo = planner.info();
  fmt::print("replan    first after an update {:.1f} ms (the same search again, the search graph patched already: {:.1f} ms), "
             "median over {} updates {:.1f} ms, {} of {} found; update + replan: median {:.1f} ms, max {:.1f} ms; "
             "search graph: {} patches, {} slots appended, landmarks {} ({} changed regions); {}\n",
             replan_first, replan_warm_ms, o.updates, median(replan_ms), replans_found, o.updates, ur_med, ur_max,
             pinfo.patches, pinfo.appended_slots, pinfo.landmarks, pinfo.changed_regions, rss_note());

  if (!o.image.empty()) {
    render::RenderOptions ro;
    ro.start = start;
    ro.goal = goal;
    ro.max_side_px = 1200;
    ro.title = fmt::format("trg bench scale: {} m at {} m, seed {}", o.size, o.resolution, o.seed);
    std::vector<render::PathLayer> layers;
    if (plan.found()) {
      render::PathLayer l;
      l.points = plan.smoothed;
      l.label = fmt::format("path {:.0f} m", path_m);
      layers.push_back(l);
    }
    render::render_png(o.image, map, nullptr, layers, ro);
    fmt::print("wrote     {}\n", o.image);
  }

  const fs::path csv = fs::path(o.out) / "scale.csv";
  std::error_code size_ec;
  const bool fresh = !fs::exists(csv) || fs::file_size(csv, size_ec) == 0;
  // appended atomically: the earlier rows copied into a new temporary, this row added, renamed over
  io::AtomicFileOptions append;
  append.append = true;
  io::AtomicFile out_file(csv.string(), append);
  std::ostream& out = out_file.stream();
  if (fresh)
    out << "size_m,resolution,cells,nodes,edges,gen_s,build_s,plan_ms,plan_status,path_m,update_median_ms,"
           "update_max_ms,replan_after_update_ms,peak_rss_mb,truncated,build_threads,build_one_thread_s,planner_ready_ms,"
           "landmarks_s,plan_warm_ms,plan_alt_ms,alt_expanded,plan_expanded,update_replan_median_ms,update_replan_max_ms,"
           "rss_after_build_mb,rss_after_planner_mb,rss_after_landmarks_mb\n";
  out << fmt::format("{},{},{:.0f},{},{},{:.3f},{:.3f},{:.3f},{},{:.2f},{:.3f},{:.3f},{:.3f},{:.1f},{},{},{:.3f},{:.1f},{:.3f},{:.3f},{:.3f},{},{},"
                     "{:.3f},{:.3f},{:.1f},{:.1f},{:.1f}\n",
                     o.size, o.resolution, cells, nodes, edges, gen_s, build_s, plan_ms,
                     plan.found() ? std::string("found") : csv_safe(to_string(plan.status)), path_m, upd_med, upd_max, replan_first,
                     peak_rss_mb(), truncated ? 1 : 0, build_threads, build_one_s, compact_ms, alt_prepare_s, plan_plain_warm_ms,
                     plan_alt_ms, alt_expanded, plan.expanded, ur_med, ur_max, rss_build, rss_planner, rss_alt);
  out_file.commit();
  fmt::print("wrote     {} (peak RSS of the process {:.0f} MB)\n", csv.string(), peak_rss_mb());
  return plan.found() ? 0 : 3;
}

}  // namespace trg::cli
