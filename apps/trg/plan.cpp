// trg plan: build the graph round the query and plan a path (commands.hpp).
#include <fmt/core.h>
#include <fmt/format.h>

#include <cmath>
#include <memory>
#include <filesystem>

#include "commands.hpp"
#include "progress.hpp"

namespace trg::cli {

namespace {

/// --safety into the parameters; a value out of range is a usage error naming the option.
void set_safety(trg::Params& p, double safety) {
  p.safety_factor = safety;
  try {
    p.validate();
  } catch (const trg::ParamError& e) {
    throw CLI::ValidationError("--safety", fmt::format("{}: {}", safety, e.what()));
  }
}

/// Maps with more cells than this get a corridor build round the query (trg plan without
/// --graph): 4e6 cells is 200 m x 200 m at 0.1 m.
constexpr double kCorridorCells = 4e6;

/// The box round start and goal with `margin` [m] on every side, clipped to the map.
trg::Box corridor_box(const trg::ElevationMap& map, trg::Point2 a, trg::Point2 b, double margin) {
  return {std::max(map.x_min(), std::min(a.x, b.x) - margin), std::max(map.y_min(), std::min(a.y, b.y) - margin),
          std::min(map.x_max(), std::max(a.x, b.x) + margin), std::min(map.y_max(), std::max(a.y, b.y) + margin)};
}

bool covers_map(const trg::ElevationMap& map, const trg::Box& b) {
  return b.x0 <= map.x_min() && b.y0 <= map.y_min() && b.x1 >= map.x_max() && b.y1 >= map.y_max();
}

/// The graph for one query on the map, into `graph`: the whole map's, or on a big map (or with
/// --build-radius) one built only in a corridor round the query, widened (margin doubled) while
/// the path runs along a side of the corridor that is not the map's edge or no path is found in
/// it. Prints which it built. The corridor's path is optimal on the corridor's graph; the whole
/// map's graph (another sampling) may hold a slightly different one. A corridor build returns
/// the planner it tried the query with (on `graph`, so that its search graph is made once);
/// the others nullptr.
std::unique_ptr<trg::Planner> build_for_query(const trg::ElevationMap& map, const trg::Params& params, trg::Point2 start,
                                              trg::Point2 goal, const MapOptions& mo, const PlanOptions& po,
                                              const trg::ZoneMask* zones, trg::Graph& graph) {
  const double cells = static_cast<double>(map.rows()) * map.cols();
  const auto t0 = Clock::now();
  if (po.build_radius) {
    const trg::Box b = corridor_box(map, start, start, *po.build_radius);
    trg::BuildResult built = build_graph(map, params, start, mo.threads, &b, zones);
    print_graph(built, seconds_since(t0));
    fmt::print("build     within {:.1f} m of the start (--build-radius): x [{:.1f}, {:.1f}] y [{:.1f}, {:.1f}]; paths are optimal on this graph only\n",
               *po.build_radius, b.x0, b.x1, b.y0, b.y1);
    graph = std::move(built.graph);
    return nullptr;
  }
  if (po.full_build || cells <= kCorridorCells) {
    trg::BuildResult built = build_graph(map, params, start, mo.threads, nullptr, zones);
    print_graph(built, seconds_since(t0));
    graph = std::move(built.graph);
    return nullptr;
  }
  double margin = std::max(10.0, 0.5 * std::hypot(goal.x - start.x, goal.y - start.y));
  for (int round = 1;; ++round) {
    const trg::Box b = corridor_box(map, start, goal, margin);
    const bool whole = covers_map(map, b);
    trg::BuildResult built = build_graph(map, params, start, mo.threads, whole ? nullptr : &b, zones);
    if (whole) {
      print_graph(built, seconds_since(t0));
      fmt::print("build     the whole map (a corridor round the query would have been as big)\n");
      graph = std::move(built.graph);
      return nullptr;
    }
    graph = std::move(built.graph);
    auto probe = std::make_unique<trg::Planner>(graph, map, params, zones);
    const trg::PlanResult r = probe->plan(start, goal);  // params hold --safety
    // a side of the corridor the path comes near (within 2 r_exp), where the map goes on
    const double near = 2.0 * params.r_exp;
    bool on_side = !r.found();
    for (const trg::Point3& p : r.path.points)
      on_side |= (p.x - b.x0 < near && b.x0 > map.x_min()) || (b.x1 - p.x < near && b.x1 < map.x_max()) ||
                 (p.y - b.y0 < near && b.y0 > map.y_min()) || (b.y1 - p.y < near && b.y1 < map.y_max());
    if (built.stats.truncated) {  // a wider corridor stops at the same bound: no point building it again
      print_graph(graph, built.stats, seconds_since(t0));
      fmt::print("build     the corridor x [{:.1f}, {:.1f}] y [{:.1f}, {:.1f}] was cut short by max_nodes: not widened{}\n", b.x0, b.x1,
                 b.y0, b.y1, on_side ? (r.found() ? " (the path runs along its side)" : " (no path in it)") : "");
      return probe;
    }
    if (!on_side) {
      print_graph(graph, built.stats, seconds_since(t0));
      const double share = 100.0 * (b.x1 - b.x0) * (b.y1 - b.y0) / ((map.x_max() - map.x_min()) * (map.y_max() - map.y_min()));
      fmt::print("build     a corridor round the query, x [{:.1f}, {:.1f}] y [{:.1f}, {:.1f}] ({:.1f} % of the map, {} round{}): "
                 "the path is optimal on the corridor's graph (--full-build builds the whole map)\n",
                 b.x0, b.x1, b.y0, b.y1, share, round, round == 1 ? "" : "s");
      return probe;
    }
    fmt::print("build     corridor x [{:.1f}, {:.1f}] y [{:.1f}, {:.1f}]: {}; widening\n", b.x0, b.x1, b.y0, b.y1,
               r.found() ? "the path runs along its side" : std::string("no path in it (") + trg::to_string(r.status) + ")");
    probe.reset();  // before the next round's graph replaces the one it reads
    margin *= 2.0;
  }
}

void print_path(const trg::PlanResult& plan, double safety, double secs) {
  fmt::print("path      Gamma = {:<4} {:.2f} m ({} waypoints, straight line {:.2f} m), W = {:.4f}, planned in {:.3f} ms ({} nodes expanded)\n",
             safety, plan.metrics.length, plan.metrics.nodes, plan.metrics.direct_distance, plan.metrics.normalised_risk,
             secs * 1e3, plan.expanded);
}

/// The file of one --compare strategy's path: "P.csv" -> "P_gamma3.csv".
std::string compare_file(const std::string& out, double safety) {
  const std::filesystem::path p(out);
  return (p.parent_path() / fmt::format("{}_gamma{}{}", p.stem().string(), safety, p.extension().string())).string();
}

}  // namespace

int run_plan(const MapOptions& mo, const PlanOptions& po) {
  trg::Point2 start = parse_xy(po.start, "--start"), goal = parse_xy(po.goal, "--goal");
  const std::vector<trg::io::ZoneFile> zone_list = zone_files(mo);
  FileGuard files;
  guard_map_inputs(files, mo);
  files.input("--graph", po.graph);
  for (const auto& f : po.outs) {
    files.output("--out", f, {".csv", ".json", ".geojson"});
    if (po.compare)
      for (const double safety : {1.0, 3.0, 10.0}) files.output("--out (--compare)", compare_file(f, safety), {".csv", ".json", ".geojson"});
  }
  files.output("--image", po.image, {".png"});
  files.output("--traversability", po.traversability, {".tif", ".tiff"});
  files.check();
  trg::Params params = load_params(mo);
  if (po.safety) set_safety(params, *po.safety);  // a bad --safety before any work
  const trg::io::LoadedMap loaded = load_map(mo);
  const trg::ElevationMap& map = loaded.map;
  print_map(loaded, mo.map);
  const trg::io::OutputFrame frame = output_frame(mo, loaded, po.lonlat);
  const trg::ZoneMask zones = load_zone_mask(zone_list, loaded);
  std::string start_hint, goal_hint;  // --lonlat: an off-map point whose swapped order is on the map
  if (po.lonlat) {
    const trg::io::LonLatTransform t(frame.crs);
    const auto swapped_hint = [&](trg::Point2 ll, const char* option) {
      try {
        const trg::Point2 q = t.from_lonlat({ll.y, ll.x});
        if (map.contains(q))
          return fmt::format("with --lonlat the order is LON,LAT: {} {:.7f},{:.7f} (swapped) would be on the map, at {}", option,
                             ll.y, ll.x, xy(q));
      } catch (const std::exception&) {
      }
      return std::string();
    };
    start_hint = swapped_hint(start, "--start");
    goal_hint = swapped_hint(goal, "--goal");
    start = t.from_lonlat(start);
    goal = t.from_lonlat(goal);
    fmt::print("frame     {} (EPSG {}): start ({:.3f}, {:.3f}), goal ({:.3f}, {:.3f})\n", frame.crs.name, frame.crs.epsg,
               start.x, start.y, goal.x, goal.y);
  }
  trg::Graph graph;
  if (!po.graph.empty()) {
    trg::io::GraphFile g = load_graph_file(po.graph, map, po.allow_map_mismatch, &zones);
    if (!mo.config.empty() || mo.seed || mo.max_nodes || !mo.robot.empty())
      fmt::print(stderr, "warning: --config/--robot/--seed/--max-nodes ignored for construction: the graph file's parameters are used\n");
    params = g.params;
    graph = std::move(g.graph);
  }
  if (po.safety) params.safety_factor = *po.safety;
  params.validate();
  print_robot(params);
  trg::render::RenderOptions ro;
  ro.max_side_px = po.image_size;
  ro.zones = &zones;  // drawn under the graph (issue 16)
  // outputs that say there is no path (JSON/GeoJSON: the status and message, no path; CSV: the
  // header only), so that no earlier "found" file is left under these names
  const auto no_path = [&](const trg::PlanResult& plan) {
    ro.start = start;
    ro.goal = goal;
    for (const auto& f : po.outs) {
      trg::io::write_plan(f, plan, params.safety_factor, frame);
      fmt::print("wrote     {} (no path: {})\n", f, trg::to_string(plan.status));
    }
    if (!po.image.empty()) {
      ro.title = fmt::format("no path: {}", trg::describe(plan.status));
      draw_picture(po.image, map, graph.node_count() > 0 ? &graph : nullptr, {}, ro);
      fmt::print("wrote     {} (no path: the map{}, start and goal)\n", po.image, graph.node_count() > 0 ? ", the graph" : "");
    }
    std::fflush(stdout);  // the summary first, also when both go to one pipe
    fmt::print(stderr, "error: no path: {}\n", plan.message);
    return kNoPath;
  };
  {  // start and goal before any graph is built: why the robot cannot stand there; --snap
    const trg::RiskModel risk(map, params, &zones);
    const PointCheck s = check_point(risk, start, "start", mo.snap, start_hint);
    const PointCheck g = check_point(risk, goal, "goal", mo.snap, goal_hint);
    if (!s.ok || !g.ok) {
      trg::PlanResult refused;
      refused.status = !s.ok ? s.status : g.status;
      refused.message = !s.ok ? s.message : g.message;
      if (!s.ok && !g.ok) refused.message += "; and " + g.message;
      return no_path(refused);
    }
    start = s.p;
    goal = g.p;
  }
  std::unique_ptr<trg::Planner> made;  // the corridor build's, when it made one on `graph`
  if (po.graph.empty()) made = build_for_query(map, params, start, goal, mo, po, &zones, graph);
  if (!po.traversability.empty()) write_traversability(po.traversability, map, params, graph, loaded.crs, &zones);
  if (!made) made = std::make_unique<trg::Planner>(graph, map, params, &zones);
  const trg::Planner& planner = *made;
  const auto t1 = Clock::now();
  const trg::PlanResult plan = planner.plan(start, goal);
  const double plan_s = seconds_since(t1);
  ro.start = start;
  ro.goal = goal;
  if (!plan.found()) return no_path(plan);
  print_path(plan, params.safety_factor, plan_s);
  // a path to a file: with --smoothed a CSV holds the smoothed path (its segments scored as
  // edges are, EdgeMode::Score); JSON and GeoJSON always hold both
  const auto write_out = [&](const std::string& f, const trg::PlanResult& r, double safety) {
    if (po.smoothed && r.found() && lower_extension(f) == ".csv") {
      trg::Path sp;
      sp.points = r.smoothed;
      const trg::PathRisk pr = trg::path_risk(sp.points, trg::RiskModel(map, params));
      for (const trg::SegmentRisk& seg : pr.segments) sp.segment_w.push_back(seg.w);
      trg::io::write_path_csv(f, sp, frame, &pr);
      return std::string(" (the smoothed path)");
    }
    trg::io::write_plan(f, r, safety, frame);
    return r.found() ? std::string() : fmt::format(" (no path: {})", trg::to_string(r.status));
  };
  for (const auto& f : po.outs) fmt::print("wrote     {}{}\n", f, write_out(f, plan, params.safety_factor));
  std::vector<trg::render::PathLayer> layers;
  const auto layer = [](const trg::PlanResult& r, double safety, const char* name, trg::render::Colour c) {
    trg::render::PathLayer l;
    l.points = r.smoothed;
    l.colour = c;
    l.label = fmt::format("{}Gamma = {}: L = {:.1f} m, W = {:.3f}", name, safety, r.metrics.length, r.metrics.normalised_risk);
    return l;
  };
  if (po.compare) {
    // the paper's three strategies side by side (Table II)
    const struct {
      double safety;
      const char* name;
      trg::render::Colour colour;
    } strategies[] = {{1.0, "optimistic, ", {0.95, 0.75, 0.0}},
                      {3.0, "balanced, ", {0.0, 0.75, 0.15}},
                      {10.0, "conservative, ", {0.1, 0.35, 1.0}}};
    for (const auto& st : strategies) {
      const auto t2 = Clock::now();
      const trg::PlanResult r = planner.plan(start, goal, st.safety);
      print_path(r, st.safety, seconds_since(t2));
      if (r.found()) layers.push_back(layer(r, st.safety, st.name, st.colour));
      for (const auto& f : po.outs) {  // each strategy's path in its own file: P_gamma1.csv, ...
        const std::string g = compare_file(f, st.safety);
        fmt::print("wrote     {}{}\n", g, write_out(g, r, st.safety));
      }
    }
  } else {
    layers.push_back(layer(plan, params.safety_factor, "TRG path, ", {0.0, 0.75, 0.15}));
  }
  if (!po.image.empty()) {
    draw_picture(po.image, map, &graph, layers, ro);
    fmt::print("wrote     {}\n", po.image);
  }
  return kOk;
}

}  // namespace trg::cli
