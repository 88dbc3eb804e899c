// Benchmarks: graph build on the bundled olinda_50m terrain (1000 x 1000 cells) and planning for
// 100 start/goal pairs at each of the paper's Short (10 m), Medium (20 m) and Long (30 m)
// straight-line distances; graph files and pictures at scale. Prints figures; asserts nothing.
//
//   build/bench/trg_bench [--map FILE] [--scale-size METRES] [google-benchmark flags]
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <numbers>
#include <random>
#include <string>

#include "trg/graph_file.hpp"
#include "trg/io.hpp"
#include "trg/manager.hpp"
#include "trg/navigator.hpp"
#include "trg/render.hpp"
#include "trg/trg.hpp"

namespace {

std::string g_map = std::string(TRG_DATA_DIR) + "/olinda_50m.tif";
double g_rss_at_start_mb = 0.0;  // before any map is loaded: shared libraries (GDAL's dominate)

/// Peak resident memory of this process [MB] (VmHWM).
double peak_rss_mb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0.0;
}

const trg::ElevationMap& map() {
  static const trg::ElevationMap m = trg::io::load_raster(g_map);
  return m;
}

trg::Point2 centre() { return {0.5 * (map().x_min() + map().x_max()), 0.5 * (map().y_min() + map().y_max())}; }

const trg::BuildResult& graph() {
  static const trg::BuildResult r = trg::GraphBuilder(map(), trg::Params{}).build(centre());
  return r;
}

/// 100 pairs at straight-line distance `dist` [m] with standable start and goal (resampled
/// otherwise, as in the paper), from a fixed seed.
std::vector<std::pair<trg::Point2, trg::Point2>> pairs(double dist) {
  const trg::ElevationMap& m = map();
  const trg::RiskModel rm(m, trg::Params{});
  std::mt19937_64 rng(1234 + static_cast<unsigned>(dist));
  std::uniform_real_distribution<double> ux(m.x_min(), m.x_max()), uy(m.y_min(), m.y_max()),
      ua(0, 2 * std::numbers::pi);
  std::vector<std::pair<trg::Point2, trg::Point2>> out;
  while (out.size() < 100) {
    const trg::Point2 s{ux(rng), uy(rng)};
    const double a = ua(rng);
    const trg::Point2 g{s.x + dist * std::cos(a), s.y + dist * std::sin(a)};
    if (!m.contains(s) || !m.contains(g)) continue;
    if (!rm.evaluate_node(s).stable || !rm.evaluate_node(g).stable) continue;
    out.emplace_back(s, g);
  }
  return out;
}

void BM_BuildGraph(benchmark::State& state) {
  const trg::ElevationMap& m = map();
  const trg::GraphBuilder builder(m, trg::Params{});
  int nodes = 0, edges = 0;
  std::size_t graph_bytes = 0;
  for (auto _ : state) {
    const trg::BuildResult r = builder.build(centre());
    nodes = r.graph.node_count();
    edges = r.graph.edge_count();
    graph_bytes = r.graph.memory_bytes();
    benchmark::DoNotOptimize(r.graph.node_count());
  }
  state.counters["graph_MB"] = graph_bytes / 1048576.0;
  state.counters["map_MB"] = m.heights().capacity() * sizeof(float) / 1048576.0;
  state.counters["nodes"] = nodes;
  state.counters["edges"] = edges;
  state.counters["peak_rss_MB"] = peak_rss_mb();
  state.counters["rss_at_start_MB"] = g_rss_at_start_mb;
  state.counters["map_cells"] = static_cast<double>(m.rows()) * m.cols();
}

/// The two checks every build, update and path risk is made of, on the bundled map: eq. 1's
/// node circle (r_robot) at random positions, and eq. 3-4's edge ellipse between random
/// positions r_exp apart (heights from the node check), in Check mode (the build's: stops at
/// the first failed condition) or Score mode (path risk: always the whole ellipse).
void BM_EvaluateNode(benchmark::State& state) {
  const trg::ElevationMap& m = map();
  const trg::RiskModel risk(m, trg::Params{});
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ux(m.x_min() + 1, m.x_max() - 1), uy(m.y_min() + 1, m.y_max() - 1);
  std::vector<trg::Point2> at(4096);
  for (trg::Point2& p : at) p = {ux(rng), uy(rng)};
  std::size_t k = 0, stable = 0, n = 0;
  for (auto _ : state) {
    const trg::NodeEval e = risk.evaluate_node(at[k++ & 4095]);
    stable += e.stable, ++n;
    benchmark::DoNotOptimize(e.z);
  }
  state.counters["stable_share"] = n ? static_cast<double>(stable) / n : 0.0;
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
}

void BM_EvaluateEdge(benchmark::State& state) {
  const trg::ElevationMap& m = map();
  const trg::Params prm;
  const trg::RiskModel risk(m, prm);
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> ux(m.x_min() + 1, m.x_max() - 1), uy(m.y_min() + 1, m.y_max() - 1), ua(0, 2 * std::numbers::pi);
  std::vector<std::pair<trg::Point3, trg::Point3>> at;
  while (at.size() < 4096) {
    const trg::Point2 a{ux(rng), uy(rng)};
    const double t = ua(rng);
    const trg::Point2 b{a.x + prm.r_exp * std::cos(t), a.y + prm.r_exp * std::sin(t)};
    const trg::NodeEval ea = risk.evaluate_node(a), eb = risk.evaluate_node(b);
    if (!ea.stable || !eb.stable) continue;
    at.push_back({{a.x, a.y, ea.z}, {b.x, b.y, eb.z}});
  }
  const trg::EdgeMode mode = state.range(0) ? trg::EdgeMode::Score : trg::EdgeMode::Check;
  std::size_t k = 0, feasible = 0, n = 0;
  for (auto _ : state) {
    const auto& [a, b] = at[k++ & 4095];
    const trg::EdgeEval e = risk.evaluate_edge(a, b, mode);
    feasible += e.feasible(), ++n;
    benchmark::DoNotOptimize(e.w);
  }
  state.counters["feasible_share"] = n ? static_cast<double>(feasible) / n : 0.0;
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
}

/// Loading a prebuilt graph file of the same graph BM_BuildGraph builds (compare the two).
void BM_LoadGraph(benchmark::State& state) {
  const std::string file = (std::filesystem::temp_directory_path() / "trg_bench_olinda.trg").string();
  trg::io::save_graph(file, graph().graph, trg::Params{}, map());
  int nodes = 0;
  for (auto _ : state) {
    const trg::io::GraphFile g = trg::io::load_graph(file);
    nodes = g.graph.node_count();
    benchmark::DoNotOptimize(nodes);
  }
  state.counters["nodes"] = nodes;
  state.counters["file_MB"] = std::filesystem::file_size(file) / 1048576.0;
  std::filesystem::remove(file);
}

void BM_Plan(benchmark::State& state) {
  const double dist = static_cast<double>(state.range(0));
  const auto problems = pairs(dist);
  const trg::BuildResult& g = graph();
  trg::Planner planner(g.graph, map(), trg::Params{});
  planner.plan(problems[0].first, problems[0].second);  // warm the planner's caches
  std::vector<double> times;
  int found = 0, runs = 0;
  double length = 0, risk = 0;
  for (auto _ : state) {
    for (const auto& [s, t] : problems) {
      const auto t0 = std::chrono::steady_clock::now();
      const trg::PlanResult r = planner.plan(s, t);
      times.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      benchmark::DoNotOptimize(r.cost);
      ++runs;
      if (r.found()) {
        ++found;
        length += r.metrics.length;
        risk += r.metrics.normalised_risk;
      }
    }
  }
  std::sort(times.begin(), times.end());
  state.counters["median_ms"] = times[times.size() / 2];
  state.counters["p90_ms"] = times[times.size() * 9 / 10];
  state.counters["max_ms"] = times.back();
  state.counters["success_%"] = 100.0 * found / runs;
  state.counters["L_path_m"] = found ? length / found : 0.0;
  state.counters["W"] = found ? risk / found : 0.0;
  state.counters["plans"] = static_cast<double>(problems.size());
  state.SetLabel(dist == 10 ? "Short" : dist == 20 ? "Medium" : "Long");
}

/// A terrain of `size` metres square at 0.05 m built from olinda_50m tiles mirrored so that
/// they join without seams (real relief, any size).
trg::ElevationMap tiled_terrain(double size) {
  const trg::ElevationMap& src = map();
  const int n = static_cast<int>(std::lround(size / src.resolution()));
  std::vector<float> h(static_cast<std::size_t>(n) * n);
  const int R = src.rows(), C = src.cols();
  for (int r = 0; r < n; ++r) {
    const int tr = r / R, rr = (tr % 2 == 0) ? r % R : R - 1 - r % R;
    for (int c = 0; c < n; ++c) {
      const int tc = c / C, cc = (tc % 2 == 0) ? c % C : C - 1 - c % C;
      h[static_cast<std::size_t>(r) * n + c] = src.at(rr, cc);
    }
  }
  return trg::ElevationMap(n, n, src.resolution(), 0.0, n * src.resolution(), std::move(h));
}

/// Graph management: one update for a 10 m x 10 m window (the robot's local map) that moves
/// along a line, on a graph over a terrain of state.range(0) metres square (prebuilt prior; the
/// truth has a 1 m wall across the line, so the updates invalidate nodes and cut edges).
void BM_LocalUpdate(benchmark::State& state) {
  const double size = static_cast<double>(state.range(0));
  const trg::ElevationMap prior = size <= 50 ? map() : tiled_terrain(size);
  trg::ElevationMap truth = prior;
  const double c = 0.5 * size;
  for (int r = 0; r < truth.rows(); ++r)
    for (int col = 0; col < truth.cols(); ++col) {
      const trg::Point2 p = truth.center_of({r, col});
      if (std::abs(p.x - (c + 3.0)) < 0.15 && std::abs(p.y - c) < 4.0) truth.at(r, col) += 1.0f;
    }
  trg::GraphManager mgr(prior, trg::Params{});
  if (mgr.build_from({c, c}) != trg::BuildStatus::Ok) {
    state.SkipWithError("cannot build from the centre");
    return;
  }
  trg::Navigator nav(mgr, trg::Params{});
  nav.set_goal({c + 8.0, c});
  const double half = 5.0, res = truth.resolution();
  const int w = static_cast<int>(2 * half / res);
  std::vector<double> update_ms, plan_ms;
  double x = c - 2.0;
  for (auto _ : state) {
    // cut the window of the truth around (x, c)
    const trg::Cell nw = truth.cell_of({x - half, c + half});
    trg::ElevationMap local(w, w, res, truth.x_min() + nw.col * res, truth.y_max() - nw.row * res);
    for (int r = 0; r < w; ++r)
      for (int col = 0; col < w; ++col) local.at(r, col) = truth.at(nw.row + r, nw.col + col);
    const auto t0 = std::chrono::steady_clock::now();
    const trg::UpdateStats st = mgr.update(local, {x, c});
    const auto t1 = std::chrono::steady_clock::now();
    nav.step({x, c});
    const auto t2 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(st.local_nodes);
    update_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    plan_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    x += 0.1;  // 0.5 m/s at 5 Hz
    if (x > c + 2.0) x = c - 2.0;
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  state.counters["update_median_ms"] = median(update_ms);
  state.counters["update_max_ms"] = *std::max_element(update_ms.begin(), update_ms.end());
  state.counters["step_median_ms"] = median(plan_ms);
  state.counters["step_max_ms"] = *std::max_element(plan_ms.begin(), plan_ms.end());
  state.counters["graph_nodes"] = mgr.graph().node_count();
  state.counters["terrain_m"] = size;
}

/// Zones at run time (issue 16): a 10 m x 10 m keep-out square added to a graph over a terrain
/// of state.range(0) metres square, then taken away again (two GraphManager::set_zones per
/// iteration, timed apart), to compare with BM_LocalUpdate's 10 m sensor window on the same graph.
void BM_SetZones(benchmark::State& state) {
  const double size = static_cast<double>(state.range(0));
  const trg::ElevationMap m = size <= 50 ? map() : tiled_terrain(size);
  trg::GraphManager mgr(m, trg::Params{});
  const double c = 0.5 * size;
  if (mgr.build_from({c, c}) != trg::BuildStatus::Ok) {
    state.SkipWithError("cannot build from the centre");
    return;
  }
  trg::ZoneMask square(m);
  for (int r = 0; r < m.rows(); ++r)
    for (int col = 0; col < m.cols(); ++col) {
      const trg::Point2 p = m.center_of({r, col});
      if (std::abs(p.x - (c + 6.0)) < 5.0 && std::abs(p.y - c) < 5.0) square.mark(r, col, trg::ZoneKind::KeepOut);
    }
  std::vector<double> add_ms, remove_ms;
  trg::UpdateStats added;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    added = mgr.set_zones(square);
    const auto t1 = std::chrono::steady_clock::now();
    const trg::UpdateStats back = mgr.set_zones(trg::ZoneMask{});
    const auto t2 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(back.revalidated);
    add_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    remove_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  state.counters["add_median_ms"] = median(add_ms);
  state.counters["remove_median_ms"] = median(remove_ms);
  state.counters["edges_rechecked"] = added.edges_checked;
  state.counters["nodes_invalidated"] = added.invalidated;
  state.counters["graph_nodes"] = mgr.graph().node_count();
  state.counters["terrain_m"] = size;
}

// ---- files and pictures at scale (issue 14, item 5) --------------------------------------------
//
// A graph over a tiled olinda terrain of --scale-size metres (default 200 m: 1.3 M edges; 400 m
// gives the 0.94 M nodes and 5.2 M edges of docs/scale.md), built once per process (with the
// default parameters, one thread) and saved to a scratch file of this process.

double g_scale_size = 200.0;

struct ScaleGraph {
  trg::ElevationMap map;
  trg::Graph graph;
  std::string file;
  double build_s = 0.0;
};

/// The scratch file of this process (removed at exit).
std::string scale_file() {
  return (std::filesystem::temp_directory_path() / ("trg_bench_scale_" + std::to_string(::getpid()) + ".trg")).string();
}

const ScaleGraph& scale_graph() {
  static const ScaleGraph g = [] {
    ScaleGraph s;
    s.map = tiled_terrain(g_scale_size);
    const auto t0 = std::chrono::steady_clock::now();
    s.graph = trg::GraphBuilder(s.map, trg::Params{}).build({0.5 * g_scale_size, 0.5 * g_scale_size}).graph;
    s.build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    s.file = scale_file();
    trg::io::save_graph(s.file, s.graph, trg::Params{}, s.map);
    return s;
  }();
  return g;
}

void scale_counters(benchmark::State& state, const ScaleGraph& g) {
  state.counters["terrain_m"] = g_scale_size;
  state.counters["nodes"] = g.graph.node_count();
  state.counters["edges"] = g.graph.live_edge_count();
  state.counters["file_MB"] = std::filesystem::file_size(g.file) / 1e6;
}

/// trg::io::load_graph of the scale graph: one read, CRC as it goes, Graph::from_data's checks.
void BM_LoadGraphAtScale(benchmark::State& state) {
  const ScaleGraph& g = scale_graph();
  for (auto _ : state) {
    const trg::io::GraphFile f = trg::io::load_graph(g.file);
    benchmark::DoNotOptimize(f.graph.node_count());
  }
  scale_counters(state, g);
  state.counters["build_s"] = g.build_s;
}

/// trg::io::save_graph of the scale graph (atomic: temporary, fsync, rename).
void BM_SaveGraphAtScale(benchmark::State& state) {
  const ScaleGraph& g = scale_graph();
  const std::string out = g.file + ".saved.trg";
  for (auto _ : state) trg::io::save_graph(out, g.graph, trg::Params{}, g.map);
  scale_counters(state, g);
  std::filesystem::remove(out);
}

/// trg::render::render_png of the scale map and graph at state.range(0) px (what `trg plan
/// --image` draws, without a path).
void BM_ImageAtScale(benchmark::State& state) {
  const ScaleGraph& g = scale_graph();
  const std::string out = g.file + ".png";
  trg::render::RenderOptions o;
  o.max_side_px = static_cast<int>(state.range(0));
  trg::render::RenderInfo info;
  for (auto _ : state) info = trg::render::render_png(out, g.map, &g.graph, {}, o);
  scale_counters(state, g);
  state.counters["per_pixel"] = info.graph_as_pixels;
  state.counters["median_edge_px"] = info.median_edge_px;
  state.counters["png_MB"] = std::filesystem::file_size(out) / 1e6;
  std::filesystem::remove(out);
}

/// The ends of the scale benchmarks' long query: the graph nodes nearest (0.2 S, 0.2 S) and
/// (0.8 S, 0.8 S), S the terrain's side; false (and the benchmark skipped) when there are none.
bool scale_query(benchmark::State& state, const ScaleGraph& g, trg::Point2& start, trg::Point2& goal) {
  const auto node_near = [&](double x, double y) {
    for (double r = 0.5;; r *= 2.0) {
      const int n = g.graph.nearest_node_within({x, y}, r);
      if (n >= 0 || r > g_scale_size) return n;
    }
  };
  const int a = node_near(0.2 * g_scale_size, 0.2 * g_scale_size), b = node_near(0.8 * g_scale_size, 0.8 * g_scale_size);
  if (a < 0 || b < 0) {
    state.SkipWithError("no graph node near the query's ends");
    return false;
  }
  start = {g.graph.node(a).p.x, g.graph.node(a).p.y};
  goal = {g.graph.node(b).p.x, g.graph.node(b).p.y};
  return true;
}

/// A long plan on the scale graph (from near (0.2 S, 0.2 S) to near (0.8 S, 0.8 S), graph
/// nodes both), with state.range(0) ALT landmarks (0: plain A*): the search and the path's
/// per-segment risk, as Planner::plan returns them.
void BM_PlanAtScale(benchmark::State& state) {
  const ScaleGraph& g = scale_graph();
  const trg::Params params;
  const trg::Planner planner(g.graph, g.map, params);
  const int landmarks = static_cast<int>(state.range(0));
  if (landmarks > 0) planner.prepare_landmarks(landmarks);
  trg::Point2 start, goal;
  if (!scale_query(state, g, start, goal)) return;
  trg::PlanResult r;
  for (auto _ : state) {
    r = planner.plan(start, goal);
    benchmark::DoNotOptimize(r.cost);
  }
  scale_counters(state, g);
  state.counters["found"] = r.found();
  state.counters["expanded"] = r.expanded;
  state.counters["path_m"] = r.metrics.length;
  state.counters["landmarks"] = landmarks;
}

/// The per-segment risk of BM_PlanAtScale's path alone (trg::path_risk, what Planner::plan
/// computes after the search; its 8-landmark time less this is about the search).
void BM_PathRiskAtScale(benchmark::State& state) {
  const ScaleGraph& g = scale_graph();
  const trg::Params params;
  const trg::Planner planner(g.graph, g.map, params);
  trg::Point2 start, goal;
  if (!scale_query(state, g, start, goal)) return;
  const trg::PlanResult r = planner.plan(start, goal);
  if (!r.found()) {
    state.SkipWithError("the query found no path");
    return;
  }
  const trg::RiskModel risk(g.map, params);
  for (auto _ : state) {
    const trg::PathRisk pr = trg::path_risk(r.path.points, risk);
    benchmark::DoNotOptimize(pr.segments.data());
  }
  scale_counters(state, g);
  state.counters["points"] = static_cast<double>(r.path.points.size());
}

}  // namespace

BENCHMARK(BM_PlanAtScale)->Arg(0)->Arg(8)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PathRiskAtScale)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_LoadGraphAtScale)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_SaveGraphAtScale)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ImageAtScale)->Arg(1200)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_LocalUpdate)->Arg(50)->Arg(400)->Unit(benchmark::kMillisecond)->Iterations(40);
BENCHMARK(BM_SetZones)->Arg(50)->Arg(400)->Unit(benchmark::kMillisecond)->Iterations(10);
BENCHMARK(BM_EvaluateNode);
BENCHMARK(BM_EvaluateEdge)->Arg(0)->Arg(1);
BENCHMARK(BM_BuildGraph)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_LoadGraph)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Plan)->Arg(10)->Arg(20)->Arg(30)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  g_rss_at_start_mb = peak_rss_mb();
  // our own flag first: --map FILE
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--map") == 0 && i + 1 < argc) {
      g_map = argv[++i];
      continue;
    }
    if (std::strcmp(argv[i], "--scale-size") == 0 && i + 1 < argc) {
      g_scale_size = std::atof(argv[++i]);
      if (!(g_scale_size >= 20.0 && g_scale_size <= 1000.0)) {
        std::fprintf(stderr, "--scale-size: metres in [20, 1000]\n");
        return 2;
      }
      continue;
    }
    rest.push_back(argv[i]);
  }
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  std::filesystem::remove(scale_file(), ec);
  return 0;
}
